// The job's 3-D view: reads the gateway's `scene3d.bin` artifact (layout: the docstring of
// server/orchestrator/scene3d.py) and draws it with three.js. World frame, metres, z up.

import * as THREE from "three";
import { OrbitControls } from "/ui/vendor/three/OrbitControls.js";

const DTYPES = { f4: Float32Array, u2: Uint16Array, u1: Uint8Array };

/** The artifact's meta and its arrays (typed views over `buffer`, no copy). */
export function decodeScene(buffer) {
  const magic = new TextDecoder().decode(new Uint8Array(buffer, 0, 4));
  if (magic !== "HRS1") throw new Error(`not a scene3d artifact (magic ${magic})`);
  const n = new DataView(buffer).getUint32(4, true);
  const head = JSON.parse(new TextDecoder().decode(new Uint8Array(buffer, 8, n)));
  const base = 8 + n;
  const arrays = {};
  for (const [name, spec] of Object.entries(head.arrays)) {
    const count = spec.shape.reduce((a, b) => a * b, 1);
    arrays[name] = { data: new DTYPES[spec.dtype](buffer, base + spec.offset, count), shape: spec.shape };
  }
  return { meta: head.meta, arrays };
}

const COLORS = {
  occupied: 0x7a8ca3,
  unknown: 0xb0b0b0,
  target: 0xd81b60,
  approach: 0x1e88e5,
  rigid: 0x37474f,
  soft: 0xef6c00,
  planned: 0x1565c0,
  executed: 0x2e7d32,
  camera: 0x6a1b9a,
};

export class View3D {
  constructor(host) {
    this.host = host;
    this.renderer = new THREE.WebGLRenderer({ antialias: false });
    this.renderer.setPixelRatio(Math.min(window.devicePixelRatio, 2));
    this.renderer.setClearColor(0xf4f6f8);
    host.appendChild(this.renderer.domElement);
    this.scene = new THREE.Scene();
    this.scene.add(new THREE.AmbientLight(0xffffff, 1.6));
    const sun = new THREE.DirectionalLight(0xffffff, 1.8);
    sun.position.set(1, -1, 2);
    this.scene.add(sun);
    this.camera = new THREE.PerspectiveCamera(45, 1, 0.01, 20);
    this.camera.up.set(0, 0, 1);
    this.camera.position.set(-0.5, -1.3, 1.1);
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.target.set(0.55, 0, 0.2);
    this.controls.update();
    this.controls.addEventListener("change", () => this.render());
    this.layers = {};
    this.visible = {};
    this.stats = { drawn: false };
    this.framed = false;
    new ResizeObserver(() => this.resize()).observe(host);
    this.resize();
  }

  resize() {
    const w = this.host.clientWidth || 640;
    const h = Math.max(240, Math.round(w * 0.6));
    this.renderer.setSize(w, h);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.render();
  }

  render() {
    this.renderer.render(this.scene, this.camera); // (controls.update() would fire "change")
  }

  setVisible(name, on) {
    this.visible[name] = on;
    if (this.layers[name]) this.layers[name].visible = on;
    this.render();
  }

  clear() {
    for (const group of Object.values(this.layers)) {
      this.scene.remove(group);
      group.traverse((o) => {
        o.geometry?.dispose();
        o.material?.dispose?.();
      });
    }
    this.layers = {};
    this.stats = { drawn: false };
    this.framed = false;
    this.render();
  }

  _layer(name) {
    if (this.layers[name]) {
      this.scene.remove(this.layers[name]);
      this.layers[name].traverse((o) => o.geometry?.dispose());
    }
    const g = new THREE.Group();
    g.visible = this.visible[name] ?? true;
    this.layers[name] = g;
    this.scene.add(g);
    return g;
  }

  /** Draw a decoded artifact (replacing what was drawn). */
  show({ meta, arrays }) {
    const s = { drawn: true, stage: meta.stage };
    const grid = meta.grid;
    const cloud = this._layer("cloud");
    if (arrays.cloud_xyz) {
      const geo = new THREE.BufferGeometry();
      geo.setAttribute("position", new THREE.BufferAttribute(arrays.cloud_xyz.data, 3));
      geo.setAttribute("color", new THREE.BufferAttribute(arrays.cloud_rgb.data, 3, true));
      cloud.add(new THREE.Points(geo, new THREE.PointsMaterial({ size: 0.005, vertexColors: true })));
      s.points = arrays.cloud_xyz.shape[0];
    }
    if (arrays.cameras) cloud.add(this._dots(arrays.cameras.data, COLORS.camera, 0.02));
    const occ = this._layer("occupied");
    if (grid && arrays.occupied) {
      s.occupied = this._voxels(occ, arrays.occupied, grid);
    }
    const unk = this._layer("unknown");
    if (grid && arrays.unknown) {
      const pts = this._centres(arrays.unknown, grid);
      const geo = new THREE.BufferGeometry();
      geo.setAttribute("position", new THREE.BufferAttribute(pts, 3));
      const mat = new THREE.PointsMaterial({ size: grid.voxel * 0.6, color: COLORS.unknown, transparent: true, opacity: 0.35 });
      unk.add(new THREE.Points(geo, mat));
      s.unknown = arrays.unknown.shape[0];
    }
    const goal = this._layer("goal");
    if (meta.target) {
      const t = meta.target;
      const sphere = new THREE.Mesh(
        new THREE.SphereGeometry(Math.max(t.radius, 0.005), 16, 12),
        new THREE.MeshBasicMaterial({ color: COLORS.target, wireframe: true }),
      );
      sphere.position.set(...t.position);
      goal.add(sphere);
      s.target = t.label;
    }
    if (arrays.candidates) {
      const c = arrays.candidates.data;
      for (let i = 0; i < arrays.candidates.shape[0]; i++) {
        const p = new THREE.Vector3(c[6 * i], c[6 * i + 1], c[6 * i + 2]);
        const d = new THREE.Vector3(c[6 * i + 3], c[6 * i + 4], c[6 * i + 5]).normalize();
        const from = p.clone().addScaledVector(d, -0.06);
        goal.add(new THREE.ArrowHelper(d, from, 0.06, COLORS.approach, 0.015, 0.008));
      }
      s.candidates = arrays.candidates.shape[0];
    }
    const arm = this._layer("arm");
    if (arrays.backbone) {
      const [w, b] = arrays.backbone.shape;
      const soft = arrays.backbone_soft.data;
      const pts = arrays.backbone.data;
      for (let k = 0; k < w; k++) {
        const opacity = w > 1 ? 0.25 + (0.75 * k) / (w - 1) : 1;
        const rigid = [];
        const segment = [];
        for (let i = 0; i < b; i++) {
          const v = new THREE.Vector3(pts[3 * (k * b + i)], pts[3 * (k * b + i) + 1], pts[3 * (k * b + i) + 2]);
          (soft[i] ? segment : rigid).push(v);
        }
        if (rigid.length) segment.unshift(rigid[rigid.length - 1]);
        arm.add(this._tube(rigid, 0.012, COLORS.rigid, opacity));
        arm.add(this._tube(segment, 0.005, COLORS.soft, opacity));
      }
      s.backbone_poses = w;
    }
    const paths = this._layer("paths");
    if (arrays.planned_tip) {
      const line = this._line(arrays.planned_tip.data, new THREE.LineDashedMaterial({ color: COLORS.planned, dashSize: 0.01, gapSize: 0.006 }));
      line.computeLineDistances();
      paths.add(line);
      s.planned = arrays.planned_tip.shape[0];
    }
    if (arrays.executed_tip) {
      paths.add(this._line(arrays.executed_tip.data, new THREE.LineBasicMaterial({ color: COLORS.executed })));
      paths.add(this._dots(arrays.executed_tip.data.slice(-3), COLORS.executed, 0.012));
      s.executed = arrays.executed_tip.shape[0];
    }
    if (!this.framed && grid) {
      const [ox, oy, oz] = grid.origin;
      const [nx, ny, nz] = grid.shape;
      const v = grid.voxel;
      const centre = new THREE.Vector3(ox + (nx * v) / 2, oy + (ny * v) / 2, oz + (nz * v) / 4);
      const extent = Math.max(nx, ny, nz) * v;
      this.controls.target.copy(centre);
      if (meta.target) centre.lerp(new THREE.Vector3(...meta.target.position), 0.5);
      this.camera.position.copy(centre).add(new THREE.Vector3(-0.3, -1.0, 0.55).normalize().multiplyScalar(0.8 * extent));
      this.controls.update();
      this.framed = true;
    }
    this.stats = s;
    this.render();
    return s;
  }

  _centres(vox, grid) {
    const n = vox.shape[0];
    const out = new Float32Array(3 * n);
    const [ox, oy, oz] = grid.origin;
    const v = grid.voxel;
    for (let i = 0; i < n; i++) {
      out[3 * i] = ox + (vox.data[3 * i] + 0.5) * v;
      out[3 * i + 1] = oy + (vox.data[3 * i + 1] + 0.5) * v;
      out[3 * i + 2] = oz + (vox.data[3 * i + 2] + 0.5) * v;
    }
    return out;
  }

  _voxels(group, vox, grid) {
    // square sprites one voxel wide: as readable as boxes at a fraction of the fill cost (the
    // page must stay quick where WebGL runs in software)
    const n = vox.shape[0];
    const geo = new THREE.BufferGeometry();
    geo.setAttribute("position", new THREE.BufferAttribute(this._centres(vox, grid), 3));
    group.add(new THREE.Points(geo, new THREE.PointsMaterial({ color: COLORS.occupied, size: grid.voxel })));
    return n;
  }

  _line(flat, material) {
    const geo = new THREE.BufferGeometry();
    geo.setAttribute("position", new THREE.BufferAttribute(new Float32Array(flat), 3));
    return new THREE.Line(geo, material);
  }

  _dots(flat, color, size) {
    const geo = new THREE.BufferGeometry();
    geo.setAttribute("position", new THREE.BufferAttribute(new Float32Array(flat), 3));
    return new THREE.Points(geo, new THREE.PointsMaterial({ color, size }));
  }

  _tube(points, radius, color, opacity) {
    if (points.length < 2) return new THREE.Group();
    const path = new THREE.CurvePath();
    for (let i = 1; i < points.length; i++) path.add(new THREE.LineCurve3(points[i - 1], points[i]));
    const geo = new THREE.TubeGeometry(path, Math.max(8, 4 * points.length), radius, 8, false);
    const mat = new THREE.MeshLambertMaterial({ color, transparent: opacity < 1, opacity });
    return new THREE.Mesh(geo, mat);
  }
}
