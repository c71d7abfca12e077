#include "web_view.hpp"

#include <cmath>
#include <cstring>
#include <vector>

#include "bed_analyser/voxel_bed.hpp"

#include "powderbed/output_file.hpp"
#include "report_html.hpp"

namespace powderbed::render {

std::size_t writeWebViewPoints(const BedProduct& bed, const std::string& path,
                               std::size_t max_spheres) {
  const BodyStore& b = bed.bodies;
  vdb::PeriodicFrame frame;
  frame.periodic = bed.periodic;
  frame.lo = bed.domain_min;
  frame.hi = bed.domain_max;
  std::vector<float> v;
  auto add = [&](const std::array<double, 3>& p, double r, std::size_t body, float kind) {
    const double s =
        std::sqrt(b.vx[body] * b.vx[body] + b.vy[body] * b.vy[body] + b.vz[body] * b.vz[body]);
    for (double x : {p[0], p[1], p[2], r, s})
      v.push_back(static_cast<float>(x));
    v.push_back(kind);
  };
  for (const auto& part : vdb::bedPrimitives(b, frame))
    for (const auto& q : part.prims) {
      const auto body = static_cast<std::size_t>(q.body);
      if (part.fibre < 0) {
        add(q.a, q.r, body, b.kind[body] == BodyKind::kClump ? 1.0f : 0.0f);
        continue;
      }
      const double len =
          std::sqrt((q.b[0] - q.a[0]) * (q.b[0] - q.a[0]) + (q.b[1] - q.a[1]) * (q.b[1] - q.a[1]) +
                    (q.b[2] - q.a[2]) * (q.b[2] - q.a[2]));
      const int n = std::max(1, static_cast<int>(std::ceil(len / std::max(q.r, 1e-12))));
      for (int k = 0; k <= n; ++k) {
        const double t = static_cast<double>(k) / n;
        add({q.a[0] + t * (q.b[0] - q.a[0]), q.a[1] + t * (q.b[1] - q.a[1]),
             q.a[2] + t * (q.b[2] - q.a[2])},
            q.r, body, 2.0f);
      }
    }
  std::size_t count = v.size() / 6;
  if (count > max_spheres) {
    // Every k-th sphere: the view stays responsive; the PNG views have them all.
    const std::size_t step = (count + max_spheres - 1) / max_spheres;
    std::vector<float> kept;
    for (std::size_t i = 0; i < count; i += step)
      kept.insert(kept.end(), v.begin() + static_cast<std::ptrdiff_t>(6 * i),
                  v.begin() + static_cast<std::ptrdiff_t>(6 * i + 6));
    v.swap(kept);
    count = v.size() / 6;
  }
  std::string bytes(v.size() * sizeof(float), '\0');
  if (!v.empty()) std::memcpy(&bytes[0], v.data(), bytes.size());  // x86-64: little-endian
  writeFileAtomically(path, bytes);
  return count;
}

namespace {

// The viewer: shaded point sprites, depth-tested; drag to turn, wheel to zoom. z is up.
const char* const kViewerScript = R"JS(
(function () {
  var canvas = document.getElementById('pb3d');
  var note = document.getElementById('pb3d-note');
  var gl = canvas.getContext('webgl', {preserveDrawingBuffer: true, antialias: true});
  if (!gl) { note.textContent = 'This browser has no WebGL: the images above show the bed.'; return; }
  var raw = atob(PB3D_DATA), bytes = new Uint8Array(raw.length);
  for (var i = 0; i < raw.length; ++i) bytes[i] = raw.charCodeAt(i);
  var d = new Float32Array(bytes.buffer), n = d.length / 6;
  var lo = [1e30, 1e30, 1e30], hi = [-1e30, -1e30, -1e30], vmax = 0;
  for (var i = 0; i < n; ++i) {
    for (var k = 0; k < 3; ++k) {
      lo[k] = Math.min(lo[k], d[6 * i + k] - d[6 * i + 3]);
      hi[k] = Math.max(hi[k], d[6 * i + k] + d[6 * i + 3]);
    }
    vmax = Math.max(vmax, d[6 * i + 4]);
  }
  var c = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), 0.5 * (lo[2] + hi[2])];
  var ext = 0.5 * Math.max(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2], 1e-9);
  var pos = new Float32Array(4 * n), col = new Float32Array(3 * n);
  for (var i = 0; i < n; ++i) {
    pos[4 * i] = (d[6 * i] - c[0]) / ext;
    pos[4 * i + 1] = (d[6 * i + 1] - c[1]) / ext;
    pos[4 * i + 2] = (d[6 * i + 2] - c[2]) / ext;
    pos[4 * i + 3] = d[6 * i + 3] / ext;
  }
  var kinds = [[0.85, 0.55, 0.25], [0.30, 0.55, 0.85], [0.20, 0.70, 0.30]];
  function colour(by) {
    for (var i = 0; i < n; ++i) {
      var rgb;
      if (by === 'kind') {
        rgb = kinds[Math.round(d[6 * i + 5])] || [0.5, 0.5, 0.5];
      } else {
        var t = vmax > 0 ? d[6 * i + 4] / vmax : 0;  // blue, cyan, yellow, red
        rgb = [Math.min(1, Math.max(0, 2 * t - 0.5)), Math.min(1, 2 * t, 2 - 2 * t + 0.5),
               Math.max(0, 1 - 2 * t)];
      }
      col[3 * i] = rgb[0]; col[3 * i + 1] = rgb[1]; col[3 * i + 2] = rgb[2];
    }
    gl.bindBuffer(gl.ARRAY_BUFFER, cbuf);
    gl.bufferData(gl.ARRAY_BUFFER, col, gl.STATIC_DRAW);
    document.getElementById('pb3d-legend').textContent = by === 'kind'
        ? 'orange: spheres, blue: clump members, green: fibres'
        : 'speed from 0 (blue) to ' + vmax.toPrecision(3) + ' m/s (red)';
  }
  function shader(type, src) {
    var s = gl.createShader(type);
    gl.shaderSource(s, src);
    gl.compileShader(s);
    return s;
  }
  var prog = gl.createProgram();
  gl.attachShader(prog, shader(gl.VERTEX_SHADER,
      'attribute vec4 p; attribute vec3 rgb; uniform mat4 mv, pr; uniform float h;' +
      'varying vec3 vc; void main() { vec4 e = mv * vec4(p.xyz, 1.0); gl_Position = pr * e;' +
      'gl_PointSize = max(1.5, h * p.w * pr[1][1] / -e.z); vc = rgb; }'));
  gl.attachShader(prog, shader(gl.FRAGMENT_SHADER,
      'precision mediump float; varying vec3 vc; void main() {' +
      'vec2 q = 2.0 * gl_PointCoord - 1.0; float r2 = dot(q, q); if (r2 > 1.0) discard;' +
      'vec3 nrm = vec3(q.x, -q.y, sqrt(1.0 - r2));' +
      'float l = 0.35 + 0.65 * max(0.0, dot(nrm, normalize(vec3(0.4, 0.6, 1.0))));' +
      'gl_FragColor = vec4(vc * l, 1.0); }'));
  gl.linkProgram(prog);
  gl.useProgram(prog);
  var pbuf = gl.createBuffer(), cbuf = gl.createBuffer();
  gl.bindBuffer(gl.ARRAY_BUFFER, pbuf);
  gl.bufferData(gl.ARRAY_BUFFER, pos, gl.STATIC_DRAW);
  var ap = gl.getAttribLocation(prog, 'p'), ac = gl.getAttribLocation(prog, 'rgb');
  gl.enableVertexAttribArray(ap);
  gl.vertexAttribPointer(ap, 4, gl.FLOAT, false, 0, 0);
  colour('speed');
  gl.enableVertexAttribArray(ac);
  gl.bindBuffer(gl.ARRAY_BUFFER, cbuf);
  gl.vertexAttribPointer(ac, 3, gl.FLOAT, false, 0, 0);
  gl.enable(gl.DEPTH_TEST);
  var yaw = -0.6, pitch = 0.5, dist = 3.2;
  function draw() {
    var w = canvas.width, h = canvas.height, f = 1 / Math.tan(0.35), a = w / h;
    var near = 0.05, far = 20;
    var pr = [f / a, 0, 0, 0, 0, f, 0, 0, 0, 0, (far + near) / (near - far), -1,
              0, 0, 2 * far * near / (near - far), 0];
    var cy = Math.cos(yaw), sy = Math.sin(yaw), cp = Math.cos(pitch), sp = Math.sin(pitch);
    // World z up: turn about z (yaw), tilt about x (pitch), then back off by dist.
    var mv = [cy, -sy * sp, sy * cp, 0, sy, cy * sp, -cy * cp, 0, 0, cp, sp, 0, 0, 0, -dist, 1];
    gl.viewport(0, 0, w, h);
    gl.clearColor(1, 1, 1, 1);
    gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    gl.uniformMatrix4fv(gl.getUniformLocation(prog, 'mv'), false, new Float32Array(mv));
    gl.uniformMatrix4fv(gl.getUniformLocation(prog, 'pr'), false, new Float32Array(pr));
    gl.uniform1f(gl.getUniformLocation(prog, 'h'), h);
    gl.drawArrays(gl.POINTS, 0, n);
  }
  var drag = null;
  canvas.addEventListener('mousedown', function (e) { drag = [e.clientX, e.clientY]; });
  window.addEventListener('mouseup', function () { drag = null; });
  window.addEventListener('mousemove', function (e) {
    if (!drag) return;
    yaw += 0.01 * (e.clientX - drag[0]);
    pitch = Math.max(-1.5, Math.min(1.5, pitch + 0.01 * (e.clientY - drag[1])));
    drag = [e.clientX, e.clientY];
    draw();
  });
  canvas.addEventListener('wheel', function (e) {
    e.preventDefault();
    dist = Math.max(0.3, Math.min(15, dist * Math.exp(0.001 * e.deltaY)));
    draw();
  }, {passive: false});
  document.getElementById('pb3d-colour').addEventListener('change', function (e) {
    colour(e.target.value);
    gl.bindBuffer(gl.ARRAY_BUFFER, cbuf);
    gl.vertexAttribPointer(ac, 3, gl.FLOAT, false, 0, 0);
    draw();
  });
  note.textContent = n + ' spheres. Drag to turn, wheel to zoom.';
  draw();
})();
)JS";

}  // namespace

std::string webViewHtml(const std::string& points_bytes, const std::string& caption) {
  return "<h2>3-D view</h2>\n<p>" + html_parts::html(caption) +
         " &middot; colour by <select id=\"pb3d-colour\"><option value=\"speed\">speed"
         "</option><option value=\"kind\">kind</option></select> <span id=\"pb3d-legend\">"
         "</span></p>\n<canvas id=\"pb3d\" width=\"1000\" height=\"600\" style=\"border:1px "
         "solid #ddd;cursor:grab\"></canvas>\n<p id=\"pb3d-note\"></p>\n<script>var PB3D_DATA "
         "= \"" +
         html_parts::base64(points_bytes) + "\";" + kViewerScript + "</script>\n";
}

}  // namespace powderbed::render
