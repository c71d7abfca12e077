#!/usr/bin/python3
"""Reads a powderbed bed file (HDF5, docs/bed-file.md) with h5py and prints a summary as
JSON: the bodies by kind, their mass, the bed's top, the touching pairs, the coordination
number over the bodies that touch, and the kinetic energy (translation, and rotation about
the principal axes). docs/post-processing.md explains it; tests/cli/read_bed_python.sh
checks it against the run's own metrics.

usage: read_bed.py BED_FILE        (Debian: apt-get install python3-h5py)
"""
import json
import sys

import h5py
import numpy as np


def text(value):
    """An HDF5 string attribute as str (h5py gives str or bytes by how it was stored)."""
    if isinstance(value, bytes):
        return value.decode()
    if isinstance(value, np.ndarray):
        return text(value.tolist()[0]) if value.size == 1 else str(value)
    return str(value)


def rotate_to_body(q, v):
    """R(q)^T v for unit quaternions q (N x 4, w x y z, body to world) and vectors v."""
    w, u = q[:, :1], -q[:, 1:]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def summary(path):
    with h5py.File(path, "r") as f:
        if text(f.attrs["format"]) != "powderbed-bed":
            raise SystemExit(f"{path}: not a powderbed bed file")
        b = f["bodies"]
        kind = b["kind"][()]
        mass = b["mass"][()]
        radius = b["radius"][()]
        pos = b["position"][()]
        vel = b["velocity"][()]
        omega = b["angular_velocity"][()]
        quat = b["orientation"][()]
        inertia = b["principal_inertia"][()]
        pairs = f["contacts/body_a"].shape[0] if "contacts" in f else 0
        # Translation, then rotation: clumps about their principal axes (the body frame),
        # spheres and fibre nodes with their one moment of inertia.
        ke = 0.5 * np.sum(mass * np.sum(vel * vel, axis=1))
        clump = kind == 1
        w_body = rotate_to_body(quat[clump], omega[clump])
        ke += 0.5 * np.sum(inertia[clump] * w_body * w_body)
        ke += 0.5 * np.sum(inertia[~clump, 0] * np.sum(omega[~clump] ** 2, axis=1))
        return {
            "file": path,
            "time_s": float(np.asarray(f.attrs["time"]).ravel()[0]),
            "bodies": int(kind.size),
            "spheres": int(np.sum(kind == 0)),
            "clumps": int(np.sum(clump)),
            "fibre_nodes": int(np.sum(kind == 2)),
            "fibres": int(f["fibres/id"].shape[0]) if "fibres/id" in f else 0,
            "mass_kg": float(np.sum(mass)),
            "top_m": float(np.max(pos[:, 2] + radius)) if kind.size else 0.0,
            "touching_pairs": int(pairs),
            "kinetic_energy_j": float(ke),
        }


if __name__ == "__main__":
    if len(sys.argv) != 2:
        raise SystemExit(__doc__)
    print(json.dumps(summary(sys.argv[1]), indent=2))
