// The head camera view: the newest JPEG, with the detection of that frame drawn over it
// (corners with their labels, the object frame's axes projected through the calibration,
// the LOST reason), and the operator's click or drag turned into image pixels.

/** Brown model (OpenCV order k1 k2 p1 p2 k3): normalised (x, y) to pixels. */
export function project(info, x, y) {
  const d = info.distortion || [];
  const [k1 = 0, k2 = 0, p1 = 0, p2 = 0, k3 = 0] = d;
  const r2 = x * x + y * y;
  const radial = 1 + k1 * r2 + k2 * r2 * r2 + k3 * r2 * r2 * r2;
  const xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x);
  const yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y;
  return [info.fx_px * xd + info.skew_px * yd + info.cx_px, info.fy_px * yd + info.cy_px];
}

function rotate(q, v) {  // q = {w, x, y, z}
  const { w, x, y, z } = q;
  const tx = 2 * (y * v[2] - z * v[1]), ty = 2 * (z * v[0] - x * v[2]), tz = 2 * (x * v[1] - y * v[0]);
  return [v[0] + w * tx + (y * tz - z * ty), v[1] + w * ty + (z * tx - x * tz), v[2] + w * tz + (x * ty - y * tx)];
}

export class CameraView {
  constructor(canvas, onPick) {
    this.canvas = canvas;
    this.ctx = canvas.getContext("2d");
    this.image = null;       // {bitmap, meta}
    this.info = null;        // CameraInfo
    this.observations = new Map();  // frame_sequence -> observation (the last few)
    this.latest = null;      // the newest observation
    this.overlay = null;     // what was drawn last, for tests: {frame_sequence, corners_px, corners_canvas}
    let down = null;
    canvas.addEventListener("mousedown", (e) => { down = this.toImage(e); });
    canvas.addEventListener("mouseup", (e) => {
      if (!down) return;
      const up = this.toImage(e);
      const side = Math.max(Math.abs(up[0] - down[0]), Math.abs(up[1] - down[1]));
      if (side < 4) onPick(up[0], up[1], 0);
      else onPick((up[0] + down[0]) / 2, (up[1] + down[1]) / 2, Math.min(50, Math.round(side / 2)));
      down = null;
    });
  }

  /** Canvas pixels per camera pixel (the canvas shows the camera's full frame). */
  scale() { return this.info ? this.canvas.width / this.info.width_px : 1; }

  toImage(e) {
    const r = this.canvas.getBoundingClientRect();
    const cx = (e.clientX - r.left) * (this.canvas.width / r.width), cy = (e.clientY - r.top) * (this.canvas.height / r.height);
    return [cx / this.scale(), cy / this.scale()];
  }

  setInfo(info) {
    this.info = info;
    this.canvas.width = 640;
    this.canvas.height = Math.round(640 * info.height_px / info.width_px);
    this.draw();
  }

  addObservation(o) {
    this.latest = o;
    this.observations.set(Number(o.frame_sequence), o);
    if (this.observations.size > 64) this.observations.delete(this.observations.keys().next().value);
    if (!this.image) this.draw();
  }

  setImage(bitmap, meta) {
    if (this.image && this.image.bitmap.close) this.image.bitmap.close();
    this.image = { bitmap, meta };
    this.draw();
  }

  draw() {
    const { ctx, canvas } = this;
    ctx.fillStyle = "#000";
    ctx.fillRect(0, 0, canvas.width, canvas.height);
    if (this.image) ctx.drawImage(this.image.bitmap, 0, 0, canvas.width, canvas.height);
    const seq = this.image ? Number(this.image.meta.frame_sequence) : null;
    const o = (seq !== null && this.observations.get(seq)) || this.latest;
    if (!o || !this.info) return;
    const s = this.scale();
    ctx.font = "14px system-ui";
    if (o.status === "FOUND" || o.status === "AMBIGUOUS") {
      const px = o.corners.map((c) => [c.position.u_px, c.position.v_px]);
      const cv = px.map(([u, v]) => [u * s, v * s]);
      ctx.strokeStyle = o.status === "FOUND" ? "#00e676" : "#ffab00";
      ctx.lineWidth = 2;
      ctx.beginPath();
      cv.forEach(([x, y], i) => (i ? ctx.lineTo(x, y) : ctx.moveTo(x, y)));
      ctx.closePath();
      ctx.stroke();
      ctx.fillStyle = "#ffeb3b";
      o.corners.forEach((c, i) => {
        ctx.beginPath();
        ctx.arc(cv[i][0], cv[i][1], 3, 0, 2 * Math.PI);
        ctx.fill();
        ctx.fillText(String(c.label), cv[i][0] + 5, cv[i][1] - 5);
      });
      this.drawAxes(o, s);
      this.overlay = { frame_sequence: Number(o.frame_sequence), image_frame_sequence: seq, corners_px: px, corners_canvas: cv, scale: s };
    } else {
      ctx.fillStyle = "#ff5252";
      ctx.fillText(`LOST: ${o.lost_reason}`, 10, 20);
      this.overlay = { frame_sequence: Number(o.frame_sequence), image_frame_sequence: seq, corners_px: [], lost: o.lost_reason };
    }
  }

  drawAxes(o, s) {
    const t = o.X_CO.translation_m, q = o.X_CO.rotation;
    const L = (o.marker_side_m || 0.05);
    const origin = [t.x, t.y, t.z];
    const toPx = (p) => project(this.info, p[0] / p[2], p[1] / p[2]).map((v) => v * s);
    const o0 = toPx(origin);
    [["#ff1744", [L, 0, 0]], ["#00e676", [0, L, 0]], ["#2979ff", [0, 0, L]]].forEach(([colour, axis]) => {
      const r = rotate(q, axis);
      const p = toPx([origin[0] + r[0], origin[1] + r[1], origin[2] + r[2]]);
      this.ctx.strokeStyle = colour;
      this.ctx.beginPath();
      this.ctx.moveTo(o0[0], o0[1]);
      this.ctx.lineTo(p[0], p[1]);
      this.ctx.stroke();
    });
  }
}
