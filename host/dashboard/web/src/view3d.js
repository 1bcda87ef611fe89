// SPDX-License-Identifier: Apache-2.0
// The 3D view: the frame, both platforms and their 16 cables, each cable coloured by its
// measured tension (blue at tau_min, green mid-range, red at tau_max). Geometry from the
// bridge's Geometry topic; pose and tensions from each state message.
// Named imports, so that esbuild leaves out the rest of three.
import {
  AmbientLight, Box3, Box3Helper, BoxGeometry, BufferGeometry, Color, GridHelper, Line, LineBasicMaterial, Mesh,
  MeshBasicMaterial, PerspectiveCamera, Quaternion, Scene, Vector3, WebGLRenderer,
} from 'three';

function tensionColor(t, lo, hi) {
  const u = Math.max(0, Math.min(1, (t - lo) / Math.max(1, hi - lo)));
  const c = new Color();
  c.setHSL((1 - u) * 0.66, 1.0, 0.5);
  return c;
}

class View3d {
  constructor(el, geometry) {
    this.g = geometry;
    const w = el.clientWidth || 600, h = el.clientHeight || 360;
    this.renderer = new WebGLRenderer({ antialias: true, preserveDrawingBuffer: false });
    this.renderer.setSize(w, h);
    el.appendChild(this.renderer.domElement);
    this.scene = new Scene();
    this.scene.background = new Color(0x0c0f13);
    const anchors = geometry.platforms.flatMap((p) => p.anchor_m);
    const lo = [0, 1, 2].map((a) => Math.min(...anchors.map((v) => v[a])));
    const hi = [0, 1, 2].map((a) => Math.max(...anchors.map((v) => v[a])));
    const c = lo.map((v, a) => (v + hi[a]) / 2);
    const span = Math.max(...hi.map((v, a) => v - lo[a]));
    this.camera = new PerspectiveCamera(45, w / h, 0.05, 100);
    this.camera.up.set(0, 0, 1);
    this.camera.position.set(c[0] + 1.3 * span, c[1] - 1.6 * span, c[2] + 0.9 * span);
    this.camera.lookAt(c[0], c[1], c[2]);
    this.scene.add(new AmbientLight(0xffffff, 0.8));
    // The frame: the anchors' bounding box.
    const box = new Box3(new Vector3(...lo), new Vector3(...hi));
    this.scene.add(new Box3Helper(box, 0x607080));
    const grid = new GridHelper(span * 1.5, 12, 0x303840, 0x202830);
    grid.rotation.x = Math.PI / 2;
    grid.position.set(c[0], c[1], lo[2]);
    this.scene.add(grid);
    this.platforms = [];
    this.cables = [];
    for (let p = 0; p < 2; ++p) {
      const gp = geometry.platforms[p];
      const att = gp.attach_PF_m.map((v) => new Vector3(...v));
      const pts = att.map((v) => [v.x, v.y]);
      const xs = pts.map((v) => v[0]), ys = pts.map((v) => v[1]);
      const sx = Math.max(0.05, Math.max(...xs) - Math.min(...xs)), sy = Math.max(0.05, Math.max(...ys) - Math.min(...ys));
      const mesh = new Mesh(new BoxGeometry(sx, sy, 0.03),
        new MeshBasicMaterial({ color: p === 0 ? 0xf5b041 : 0x5dade2 }));
      this.scene.add(mesh);
      // The workspace box of the platform, dashed.
      const wb = new Box3(new Vector3(...gp.ws_lo_m), new Vector3(...gp.ws_hi_m));
      this.scene.add(new Box3Helper(wb, p === 0 ? 0x7a5a20 : 0x2a5a7a));
      const lines = [];
      for (let i = 0; i < 8; ++i) {
        const geo = new BufferGeometry().setFromPoints([new Vector3(...gp.anchor_m[i]), new Vector3()]);
        const line = new Line(geo, new LineBasicMaterial({ color: 0x888888 }));
        this.scene.add(line);
        lines.push(line);
      }
      this.platforms.push({ mesh, att });
      this.cables.push(lines);
    }
    this.renderer.render(this.scene, this.camera);
  }

  update(s) {
    // Software WebGL on an operator's PC without a GPU is costly: 5 Hz is enough for a glance,
    // the numbers on the page update at the full rate.
    const now = performance.now();
    if (this.lastDraw !== undefined && now - this.lastDraw < 200) return;
    this.lastDraw = now;
    for (let p = 0; p < 2; ++p) {
      const ps = s.platforms[p];
      const pos = new Vector3(...ps.p_m.map((v) => v ?? 0));
      const [w, x, y, z] = ps.q_wxyz.map((v) => v ?? 0);
      const q = new Quaternion(x, y, z, w);
      if (q.lengthSq() < 0.5) q.set(0, 0, 0, 1);
      q.normalize();
      const pl = this.platforms[p];
      pl.mesh.position.copy(pos);
      pl.mesh.quaternion.copy(q);
      for (let i = 0; i < 8; ++i) {
        const line = this.cables[p][i];
        const end = pl.att[i].clone().applyQuaternion(q).add(pos);
        const arr = line.geometry.attributes.position.array;
        arr[3] = end.x; arr[4] = end.y; arr[5] = end.z;
        line.geometry.attributes.position.needsUpdate = true;
        const r = ps.reels.find((e) => e.node === i);
        line.material.color = r ? tensionColor(r.tension_N ?? 0, ps.tau_min_N ?? 0, ps.tau_max_N ?? 1000) : new Color(0x444444);
      }
    }
    this.renderer.render(this.scene, this.camera);
  }
}

window.CdliView3d = View3d;
