// The 3D view's renderer: column-major 4x4 matrices, meshes of the model's shapes (baked to their sizes, in
// the shape's frame; a capsule's or cylinder's axis is x, SAPIEN's convention) and one WebGL2 program with a
// directional plus ambient light. Plain WebGL2, nothing fetched: the page must work with no internet.
"use strict";

const M4 = {
  ident() { const m = new Float32Array(16); m[0] = m[5] = m[10] = m[15] = 1; return m; },
  mul(a, b) {
    const o = new Float32Array(16);
    for (let c = 0; c < 4; c++) for (let r = 0; r < 4; r++) {
      let s = 0;
      for (let k = 0; k < 4; k++) s += a[k * 4 + r] * b[c * 4 + k];
      o[c * 4 + r] = s;
    }
    return o;
  },
  perspective(fovy, aspect, near, far) {
    const f = 1 / Math.tan(fovy / 2), o = new Float32Array(16);
    o[0] = f / aspect; o[5] = f; o[10] = (far + near) / (near - far); o[11] = -1;
    o[14] = 2 * far * near / (near - far);
    return o;
  },
  lookAt(eye, at, up) {
    const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    const norm = (v) => { const l = Math.hypot(...v) || 1; return v.map((x) => x / l); };
    const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
    const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    const z = norm(sub(eye, at)), x = norm(cross(up, z)), y = cross(z, x);
    return new Float32Array([x[0], y[0], z[0], 0, x[1], y[1], z[1], 0, x[2], y[2], z[2], 0,
      -dot(x, eye), -dot(y, eye), -dot(z, eye), 1]);
  },
  // a pose [x, y, z, qw, qx, qy, qz] as a matrix
  pose(p) {
    const [x, y, z, w, i, j, k] = p, o = new Float32Array(16);
    o[0] = 1 - 2 * (j * j + k * k); o[1] = 2 * (i * j + w * k); o[2] = 2 * (i * k - w * j);
    o[4] = 2 * (i * j - w * k); o[5] = 1 - 2 * (i * i + k * k); o[6] = 2 * (j * k + w * i);
    o[8] = 2 * (i * k + w * j); o[9] = 2 * (j * k - w * i); o[10] = 1 - 2 * (i * i + j * j);
    o[12] = x; o[13] = y; o[14] = z; o[15] = 1;
    return o;
  },
  apply(m, v) {  // -> [x, y, z, w]
    const o = [0, 0, 0, 0];
    for (let r = 0; r < 4; r++) o[r] = m[r] * v[0] + m[4 + r] * v[1] + m[8 + r] * v[2] + m[12 + r];
    return o;
  },
};

// ---- meshes: flat arrays of triangles (x, y, z, nx, ny, nz per vertex) ------------------------------------------
const Mesh = {
  box(hx, hy, hz) {
    const out = [];
    const face = (n, u, v) => {  // the face whose normal is n, spanned by u and v (half sizes included)
      const c = [n[0] * hx, n[1] * hy, n[2] * hz];
      const q = [[-1, -1], [1, -1], [1, 1], [-1, -1], [1, 1], [-1, 1]];
      for (const [a, b] of q) out.push(c[0] + a * u[0] + b * v[0], c[1] + a * u[1] + b * v[1],
        c[2] + a * u[2] + b * v[2], ...n);
    };
    face([1, 0, 0], [0, hy, 0], [0, 0, hz]); face([-1, 0, 0], [0, hy, 0], [0, 0, hz]);
    face([0, 1, 0], [hx, 0, 0], [0, 0, hz]); face([0, -1, 0], [hx, 0, 0], [0, 0, hz]);
    face([0, 0, 1], [hx, 0, 0], [0, hy, 0]); face([0, 0, -1], [hx, 0, 0], [0, hy, 0]);
    return out;
  },
  quad() {  // [-1, 1] squared in the xy plane, facing up
    return [[-1, -1], [1, -1], [1, 1], [-1, -1], [1, 1], [-1, 1]].flatMap(([x, y]) => [x, y, 0, 0, 0, 1]);
  },
  // a solid of revolution about x: profile points [x, rho, nx, nrho]
  lathe(profile, seg = 20) {
    const out = [], at = (p, a) => [p[0], p[1] * Math.cos(a), p[1] * Math.sin(a), p[2], p[3] * Math.cos(a),
      p[3] * Math.sin(a)];
    for (let i = 0; i + 1 < profile.length; i++) for (let s = 0; s < seg; s++) {
      const a0 = 2 * Math.PI * s / seg, a1 = 2 * Math.PI * (s + 1) / seg;
      const p00 = at(profile[i], a0), p01 = at(profile[i], a1), p10 = at(profile[i + 1], a0),
        p11 = at(profile[i + 1], a1);
      out.push(...p00, ...p10, ...p11, ...p00, ...p11, ...p01);
    }
    return out;
  },
  arc(r, cx, from, to, n) {  // profile points of a sphere's arc centred at x = cx, angles from the +x axis
    const pts = [];
    for (let i = 0; i <= n; i++) {
      const th = from + (to - from) * i / n;
      pts.push([cx + r * Math.cos(th), r * Math.sin(th), Math.cos(th), Math.sin(th)]);
    }
    return pts;
  },
  sphere(r) { return Mesh.lathe(Mesh.arc(r, 0, 0, Math.PI, 10)); },
  capsule(r, hl) {
    return Mesh.lathe([...Mesh.arc(r, hl, 0, Math.PI / 2, 5), ...Mesh.arc(r, -hl, Math.PI / 2, Math.PI, 5)]);
  },
  cylinder(r, hl) {
    return Mesh.lathe([[hl, 0, 1, 0], [hl, r, 1, 0], [hl, r, 0, 1], [-hl, r, 0, 1], [-hl, r, -1, 0], [-hl, 0, -1, 0]]);
  },
  of(kind, size) {
    if (kind === "box") return Mesh.box(size[0], size[1], size[2]);
    if (kind === "sphere") return Mesh.sphere(size[0]);
    if (kind === "capsule") return Mesh.capsule(size[0], size[1]);
    return Mesh.cylinder(size[0], size[1]);
  },
};

const VS = `#version 300 es
in vec3 aPos; in vec3 aNormal;
uniform mat4 uVP, uM;
out vec3 vN;
void main() { vN = mat3(uM) * aNormal; gl_Position = uVP * uM * vec4(aPos, 1.0); }`;
const FS = `#version 300 es
precision mediump float;
in vec3 vN; uniform vec4 uColor; uniform float uLit; out vec4 o;
void main() {
  if (uLit < 0.5) { o = uColor; return; }
  vec3 n = normalize(vN);
  float sun = max(dot(n, normalize(vec3(0.35, 0.25, 0.9))), 0.0), sky = 0.5 + 0.5 * n.z;
  o = vec4(uColor.rgb * (0.32 + 0.18 * sky + 0.55 * sun), uColor.a);
}`;

function hexColor(hex, alpha = 1) {
  const v = parseInt(hex.slice(1), 16);
  return [(v >> 16 & 255) / 255, (v >> 8 & 255) / 255, (v & 255) / 255, alpha];
}

// The WebGL2 state: one program, vertex arrays per mesh, a scratch buffer for lines drawn once. ``antialias``
// costs a software renderer (Chromium without a GPU) several times the draw: the live page goes without it.
class Renderer {
  constructor(canvas, antialias = true) {
    const gl = canvas.getContext("webgl2", { antialias, alpha: false });
    if (!gl) throw new Error("this browser has no WebGL2");
    this.gl = gl;
    const sh = (type, src) => {
      const s = gl.createShader(type);
      gl.shaderSource(s, src); gl.compileShader(s);
      if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) throw new Error(gl.getShaderInfoLog(s));
      return s;
    };
    const p = gl.createProgram();
    gl.attachShader(p, sh(gl.VERTEX_SHADER, VS)); gl.attachShader(p, sh(gl.FRAGMENT_SHADER, FS));
    gl.bindAttribLocation(p, 0, "aPos"); gl.bindAttribLocation(p, 1, "aNormal");
    gl.linkProgram(p);
    if (!gl.getProgramParameter(p, gl.LINK_STATUS)) throw new Error(gl.getProgramInfoLog(p));
    this.u = Object.fromEntries(["uVP", "uM", "uColor", "uLit"].map((n) => [n, gl.getUniformLocation(p, n)]));
    gl.useProgram(p);
    gl.enable(gl.DEPTH_TEST);
    gl.blendFunc(gl.SRC_ALPHA, gl.ONE_MINUS_SRC_ALPHA);
    this.lineVao = gl.createVertexArray(); this.lineBuf = gl.createBuffer();
    gl.bindVertexArray(this.lineVao);
    gl.bindBuffer(gl.ARRAY_BUFFER, this.lineBuf);
    gl.enableVertexAttribArray(0); gl.vertexAttribPointer(0, 3, gl.FLOAT, false, 12, 0);
    gl.bindVertexArray(null);
  }
  mesh(tris) {  // -> {vao, n}
    const gl = this.gl, vao = gl.createVertexArray(), buf = gl.createBuffer();
    gl.bindVertexArray(vao);
    gl.bindBuffer(gl.ARRAY_BUFFER, buf);
    gl.bufferData(gl.ARRAY_BUFFER, new Float32Array(tris), gl.STATIC_DRAW);
    gl.enableVertexAttribArray(0); gl.vertexAttribPointer(0, 3, gl.FLOAT, false, 24, 0);
    gl.enableVertexAttribArray(1); gl.vertexAttribPointer(1, 3, gl.FLOAT, false, 24, 12);
    gl.bindVertexArray(null);
    return { vao, n: tris.length / 6 };
  }
  begin(width, height, vp, clear) {
    const gl = this.gl;
    gl.viewport(0, 0, width, height);
    gl.clearColor(...clear); gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    gl.uniformMatrix4fv(this.u.uVP, false, vp);
  }
  draw(mesh, model, color, lit = true) {
    const gl = this.gl;
    gl.uniformMatrix4fv(this.u.uM, false, model);
    gl.uniform4fv(this.u.uColor, color); gl.uniform1f(this.u.uLit, lit ? 1 : 0);
    gl.bindVertexArray(mesh.vao); gl.drawArrays(gl.TRIANGLES, 0, mesh.n);
  }
  lines(points, color, strip = false) {  // points: flat x, y, z
    const gl = this.gl;
    gl.uniformMatrix4fv(this.u.uM, false, M4.ident());
    gl.uniform4fv(this.u.uColor, color); gl.uniform1f(this.u.uLit, 0);
    gl.bindVertexArray(this.lineVao);
    gl.bindBuffer(gl.ARRAY_BUFFER, this.lineBuf);
    gl.bufferData(gl.ARRAY_BUFFER, new Float32Array(points), gl.STREAM_DRAW);
    gl.drawArrays(strip ? gl.LINE_STRIP : gl.LINES, 0, points.length / 3);
  }
  translucent(on) {
    const gl = this.gl;
    if (on) { gl.enable(gl.BLEND); gl.depthMask(false); } else { gl.disable(gl.BLEND); gl.depthMask(true); }
  }
}
