// The large 3D view of a morph3d figure (three.js): a perspective camera that
// follows the centre of mass, a ground with a metre grid that takes the
// figure's shadow, limbs as rods and joints as balls. Drag to orbit, wheel to
// zoom, arrow keys to orbit from the keyboard. evo's 3D traces are z-up;
// three.js is y-up, so a trace point (x, y, z) is drawn at (x, z, -y).
import * as THREE from '/static/vendor/three.module.js';

const LIMB_RADIUS = 0.025;
const LABEL_REACH = 6;  // metre labels this far either side of the target

function toThree(trace, t, p, out) {
  const q = trace.pointAt(t, p, [0, 0, 0]);
  return out.set(q[0], q[2], -q[1]);
}

export class View3D {
  constructor(container, trace, signal) {
    this.trace = trace;
    this.azimuth = -0.9;
    this.elevation = 0.38;
    this.distance = Math.max(1.6, trace.reach * 3.4);
    const width = container.clientWidth || 900, height = 440;
    this.renderer = new THREE.WebGLRenderer({antialias: false});
    this.renderer.setPixelRatio(window.devicePixelRatio || 1);
    this.renderer.setSize(width, height, false);  // CSS sizes the element
    this.renderer.shadowMap.enabled = true;
    this.renderer.shadowMap.type = THREE.PCFShadowMap;
    const canvas = this.renderer.domElement;
    canvas.id = 'view3d';
    canvas.tabIndex = 0;
    canvas.setAttribute('role', 'img');
    canvas.setAttribute('aria-label', `${trace.genome} in 3D: drag or use the arrow keys to orbit, the wheel to zoom`);
    container.append(canvas);
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0xf3f6fa);
    this.camera = new THREE.PerspectiveCamera(45, width / height, 0.05, 200);
    this.addLights();
    this.addGround();
    this.addFigure();
    this.addLabels();
    this.bindOrbit(canvas, signal);
    signal.addEventListener('abort', () => this.renderer.dispose(), {once: true});
  }

  addLights() {
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x8090a0, 1.4));
    this.sun = new THREE.DirectionalLight(0xffffff, 2.2);
    this.sun.castShadow = true;
    this.sun.shadow.mapSize.set(1024, 1024);
    const s = this.sun.shadow.camera;
    s.left = -4; s.right = 4; s.top = 4; s.bottom = -4; s.near = 0.5; s.far = 30;
    this.scene.add(this.sun, this.sun.target);
  }

  // A 200 m ground whose texture draws a line every metre (every fifth
  // darker), so the grid takes shadows and recedes smoothly with the ground.
  addGround() {
    const cells = 5, size = 640;
    const canvas = document.createElement('canvas');
    canvas.width = canvas.height = size;
    const ctx = canvas.getContext('2d');
    ctx.fillStyle = '#d4dae2';
    ctx.fillRect(0, 0, size, size);
    ctx.fillStyle = '#9aa3b1';
    const cell = size / cells;
    for (let i = 0; i < cells; ++i) {
      ctx.fillRect(i * cell, 0, 3, size);
      ctx.fillRect(0, i * cell, size, 3);
    }
    ctx.fillStyle = '#5d6778';
    ctx.fillRect(0, 0, 5, size);
    ctx.fillRect(0, 0, size, 5);
    const texture = new THREE.CanvasTexture(canvas);
    texture.wrapS = texture.wrapT = THREE.RepeatWrapping;
    texture.repeat.set(200 / cells, 200 / cells);
    texture.anisotropy = Math.min(4, this.renderer.capabilities.getMaxAnisotropy());
    texture.colorSpace = THREE.SRGBColorSpace;
    const ground = new THREE.Mesh(new THREE.PlaneGeometry(200, 200),
        new THREE.MeshLambertMaterial({map: texture}));
    ground.rotation.x = -Math.PI / 2;
    ground.receiveShadow = true;
    this.scene.add(ground);
    this.scene.fog = new THREE.Fog(0xf3f6fa, 12, 40);
  }

  // Metre labels along the x axis (the direction fitness counts), a pool of
  // sprites around the camera's target, each redrawn when its metre changes.
  addLabels() {
    this.labels = [];
    for (let i = 0; i < 2 * LABEL_REACH + 1; ++i) {
      const canvas = document.createElement('canvas');
      canvas.width = 128;
      canvas.height = 48;
      const texture = new THREE.CanvasTexture(canvas);
      texture.colorSpace = THREE.SRGBColorSpace;
      const sprite = new THREE.Sprite(new THREE.SpriteMaterial({map: texture, depthWrite: false}));
      sprite.scale.set(0.32, 0.12, 1);
      this.scene.add(sprite);
      this.labels.push({sprite, canvas, texture, metre: null});
    }
  }

  placeLabels(centreX) {
    const first = Math.round(centreX) - LABEL_REACH;
    this.labels.forEach((label, i) => {
      const metre = first + i;
      label.sprite.position.set(metre, 0.07, 0.18);
      if (label.metre === metre) return;
      label.metre = metre;
      const ctx = label.canvas.getContext('2d');
      ctx.clearRect(0, 0, 128, 48);
      ctx.fillStyle = '#2b3444';
      ctx.font = 'bold 30px system-ui, sans-serif';
      ctx.textAlign = 'center';
      ctx.textBaseline = 'middle';
      ctx.fillText(`${metre} m`, 64, 24);
      label.texture.needsUpdate = true;
    });
  }

  addFigure() {
    const limbMaterial = new THREE.MeshLambertMaterial({color: 0x1f2a3c});
    const headMaterial = new THREE.MeshLambertMaterial({color: 0xe4572e});
    const rod = new THREE.CylinderGeometry(LIMB_RADIUS, LIMB_RADIUS, 1, 12);
    rod.translate(0, 0.5, 0);
    rod.rotateX(Math.PI / 2);  // along +z, so lookAt aims it
    this.rods = this.trace.limbs.map(() => {
      const mesh = new THREE.Mesh(rod, limbMaterial);
      mesh.castShadow = true;
      this.scene.add(mesh);
      return mesh;
    });
    this.balls = [];
    for (let p = 0; p < this.trace.nodeCount; ++p) {
      const r = p === 0 ? LIMB_RADIUS * 3 : LIMB_RADIUS * 1.6;
      const ball = new THREE.Mesh(new THREE.SphereGeometry(r, 16, 12), p === 0 ? headMaterial : limbMaterial);
      ball.castShadow = true;
      this.scene.add(ball);
      this.balls.push(ball);
    }
    this.points = Array.from({length: this.trace.nodeCount + 1}, () => new THREE.Vector3());
  }

  bindOrbit(canvas, signal) {
    let dragging = null;
    const opts = {signal};
    canvas.addEventListener('pointerdown', e => {
      dragging = [e.clientX, e.clientY];
      canvas.setPointerCapture(e.pointerId);
    }, opts);
    canvas.addEventListener('pointermove', e => {
      if (!dragging) return;
      this.orbit((e.clientX - dragging[0]) * -0.008, (e.clientY - dragging[1]) * 0.006);
      dragging = [e.clientX, e.clientY];
    }, opts);
    canvas.addEventListener('pointerup', () => { dragging = null; }, opts);
    canvas.addEventListener('wheel', e => {
      e.preventDefault();
      this.distance = Math.min(40, Math.max(1, this.distance * Math.exp(e.deltaY * 0.001)));
    }, {signal, passive: false});
    canvas.addEventListener('keydown', e => {
      const moves = {ArrowLeft: [0.1, 0], ArrowRight: [-0.1, 0], ArrowUp: [0, 0.06], ArrowDown: [0, -0.06]};
      if (moves[e.key]) {
        e.preventDefault();
        this.orbit(...moves[e.key]);
      }
    }, opts);
  }

  orbit(dAzimuth, dElevation) {
    this.azimuth += dAzimuth;
    this.elevation = Math.min(1.45, Math.max(0.05, this.elevation + dElevation));
  }

  draw(t) {
    const trace = this.trace;
    for (let p = 0; p <= trace.nodeCount; ++p) toThree(trace, t, p, this.points[p]);
    trace.limbs.forEach(([a, b], i) => {
      const rod = this.rods[i];
      rod.position.copy(this.points[a]);
      rod.scale.set(1, 1, Math.max(1e-4, this.points[a].distanceTo(this.points[b])));
      rod.lookAt(this.points[b]);
    });
    for (let p = 0; p < trace.nodeCount; ++p) this.balls[p].position.copy(this.points[p]);
    const [cx, cy] = trace.cameraAt(t);
    const target = new THREE.Vector3(cx, trace.height * 0.35, -cy);
    const c = Math.cos(this.elevation);
    this.camera.position.set(target.x + this.distance * c * Math.cos(this.azimuth),
                             target.y + this.distance * Math.sin(this.elevation),
                             target.z - this.distance * c * Math.sin(this.azimuth));
    this.camera.lookAt(target);
    this.placeLabels(cx);
    this.sun.position.set(target.x + 3, 8, target.z + 4);
    this.sun.target.position.copy(target);
    this.renderer.render(this.scene, this.camera);
  }
}
