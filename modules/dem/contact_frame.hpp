// The kinematics every contact shares (sphere pairs, walls, fibre segments): the
// velocity of a body's material point at an arm from its centre, and the moment of a
// force about it. One definition, so that the three contact loops cannot drift apart;
// inline, in the operation order the loops always used (the same bits).
#pragma once

namespace powderbed::dem {

/// out = v + w x arm: the velocity of the material point at `arm` from the centre of a
/// body moving at v and spinning at w.
inline void pointVelocity(const double v[3], const double w[3], const double arm[3],
                          double out[3]) {
  out[0] = v[0] + w[1] * arm[2] - w[2] * arm[1];
  out[1] = v[1] + w[2] * arm[0] - w[0] * arm[2];
  out[2] = v[2] + w[0] * arm[1] - w[1] * arm[0];
}

/// t = arm x f: the moment about a body's centre of a force f acting at `arm`.
inline void momentOf(const double arm[3], const double f[3], double t[3]) {
  t[0] = arm[1] * f[2] - arm[2] * f[1];
  t[1] = arm[2] * f[0] - arm[0] * f[2];
  t[2] = arm[0] * f[1] - arm[1] * f[0];
}

/// t = -(arm x f): the moment of the reaction -f (side b of a contact).
inline void reactionMomentOf(const double arm[3], const double f[3], double t[3]) {
  t[0] = -(arm[1] * f[2] - arm[2] * f[1]);
  t[1] = -(arm[2] * f[0] - arm[0] * f[2]);
  t[2] = -(arm[0] * f[1] - arm[1] * f[0]);
}

}  // namespace powderbed::dem
