"use strict";
(function () {
  const data = JSON.parse(document.getElementById("regroup-data").textContent);
  const F = data.frames, M = data.flown.length, N = data.drone_count;
  // Decode: first positions in cm, then one signed byte per coordinate per frame (cm changes).
  const raw = atob(data.deltas);
  const pos = new Float32Array(F * M * 3);
  const cur = new Int32Array(M * 3);
  for (let j = 0; j < M; j++) for (let c = 0; c < 3; c++) cur[j * 3 + c] = data.first_cm[j][c];
  for (let i = 0; i < M * 3; i++) pos[i] = cur[i] / 100;
  for (let f = 1; f < F; f++) {
    const base = (f - 1) * M * 3;
    for (let i = 0; i < M * 3; i++) {
      let b = raw.charCodeAt(base + i);
      if (b > 127) b -= 256;
      cur[i] += b;
      pos[f * M * 3 + i] = cur[i] / 100;
    }
  }
  const flownFrames = data.frames_flown;
  const indexOf = new Map(data.flown.map((d, j) => [d, j]));

  // Bounds over slots and every position, with a margin.
  let lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
  const grow = (x, y, z) => {
    lo = [Math.min(lo[0], x), Math.min(lo[1], y), Math.min(lo[2], z)];
    hi = [Math.max(hi[0], x), Math.max(hi[1], y), Math.max(hi[2], z)];
  };
  for (const s of data.slots) grow(s[0], s[1], s[2]);
  for (let f = 0; f < F; f += Math.max(1, Math.floor(F / 50)))
    for (let j = 0; j < M; j++) if (f < flownFrames[j]) {
      const i = (f * M + j) * 3; grow(pos[i], pos[i + 1], pos[i + 2]);
    }
  const pad = Math.max(1, 0.05 * Math.max(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]));
  for (let c = 0; c < 3; c++) { lo[c] -= pad; hi[c] += pad; }

  const views = [
    { canvas: document.getElementById("top"), a: 0, b: 1 },
    { canvas: document.getElementById("side"), a: 0, b: 2 },
  ];
  for (const v of views) {
    v.ctx = v.canvas.getContext("2d");
    const w = v.canvas.width, h = v.canvas.height;
    const sa = (hi[v.a] - lo[v.a]), sb = (hi[v.b] - lo[v.b]);
    v.scale = Math.min(w / sa, h / sb);
    v.ox = (w - sa * v.scale) / 2; v.oy = (h - sb * v.scale) / 2;
    v.px = (x) => v.ox + (x - lo[v.a]) * v.scale;
    v.py = (y) => v.canvas.height - (v.oy + (y - lo[v.b]) * v.scale);
  }

  let time = 0, playing = false, speed = 1, last = null, trails = true, frameCount = 0;
  const duration = data.duration;

  // Position of flown drone j at time t (linear between frames), or null once it has left.
  function at(j, t, out) {
    const x = t / data.frame_dt;
    const f = Math.min(F - 1, Math.floor(x));
    if (f >= flownFrames[j]) return null;
    const g = Math.min(f + 1, flownFrames[j] - 1, F - 1);
    const w = x - f;
    const i = (f * M + j) * 3, k = (g * M + j) * 3;
    out[0] = pos[i] + (pos[k] - pos[i]) * w;
    out[1] = pos[i + 1] + (pos[k + 1] - pos[i + 1]) * w;
    out[2] = pos[i + 2] + (pos[k + 2] - pos[i + 2]) * w;
    return out;
  }

  let dcSoFar = Infinity;
  function closestUpTo(t) {
    let best = Infinity;
    const last = Math.min(F - 1, Math.floor(t / data.frame_dt + 1e-9));
    for (let f = 0; f <= last; f++) { const c = data.closest[f]; if (c && c[2] < best) best = c[2]; }
    return best;
  }

  const p = [0, 0, 0];
  function draw() {
    frameCount++;
    const f = Math.min(F - 1, Math.floor(time / data.frame_dt + 1e-9));
    for (const v of views) {
      const ctx = v.ctx, w = v.canvas.width, h = v.canvas.height;
      ctx.clearRect(0, 0, w, h);
      const r = Math.max(1.5, data.drone_radius * v.scale);
      ctx.strokeStyle = "#bbb"; ctx.lineWidth = 1;
      ctx.beginPath();
      for (const s of data.slots) {
        const x = v.px(s[v.a]), y = v.py(s[v.b]);
        ctx.moveTo(x + r, y); ctx.arc(x, y, r, 0, 2 * Math.PI);
      }
      ctx.stroke();
      if (trails && M <= 5000) {
        ctx.strokeStyle = "rgba(40,90,200,0.25)";
        ctx.beginPath();
        const back = Math.max(0, f - Math.round(1.5 / data.frame_dt));
        for (let j = 0; j < M; j++) {
          const end = Math.min(f, flownFrames[j] - 1);
          if (end <= back) continue;
          let i = (back * M + j) * 3;
          ctx.moveTo(v.px(pos[i + v.a]), v.py(pos[i + v.b]));
          for (let g = back + 1; g <= end; g++) {
            i = (g * M + j) * 3;
            ctx.lineTo(v.px(pos[i + v.a]), v.py(pos[i + v.b]));
          }
        }
        ctx.stroke();
      }
      ctx.fillStyle = "#2859c8";
      ctx.beginPath();
      for (let j = 0; j < M; j++) {
        if (!at(j, time, p)) continue;
        const x = v.px(p[v.a]), y = v.py(p[v.b]);
        ctx.moveTo(x + r, y); ctx.arc(x, y, r, 0, 2 * Math.PI);
      }
      ctx.fill();
      if (M <= 60) {
        // Small swarms: each drone's number beside it (the closest pair is named by number).
        ctx.fillStyle = "#333"; ctx.font = "11px sans-serif";
        for (let j = 0; j < M; j++) {
          if (!at(j, time, p)) continue;
          ctx.fillText(String(data.flown[j] + 1), v.px(p[v.a]) + r + 2, v.py(p[v.b]) - r - 1);
        }
      }
      ctx.strokeStyle = "#d22"; ctx.lineWidth = 2;
      ctx.beginPath();
      for (const q of data.failed_at_start_positions) {
        const x = v.px(q[v.a]), y = v.py(q[v.b]), s = Math.max(3, r * 0.7);
        ctx.moveTo(x - s, y - s); ctx.lineTo(x + s, y + s);
        ctx.moveTo(x - s, y + s); ctx.lineTo(x + s, y - s);
      }
      for (const e of data.failures) {
        if (e.t > time) continue;
        const x = v.px(e.position[v.a]), y = v.py(e.position[v.b]), s = Math.max(4, r);
        ctx.moveTo(x - s, y - s); ctx.lineTo(x + s, y + s);
        ctx.moveTo(x - s, y + s); ctx.lineTo(x + s, y - s);
      }
      ctx.stroke();
      const c = data.closest[f];
      if (c) {
        const a = at(indexOf.get(c[0]), time, [0, 0, 0]), b = at(indexOf.get(c[1]), time, [0, 0, 0]);
        if (a && b) {
          ctx.strokeStyle = "#d22"; ctx.lineWidth = 1.5;
          ctx.beginPath(); ctx.moveTo(v.px(a[v.a]), v.py(a[v.b])); ctx.lineTo(v.px(b[v.a]), v.py(b[v.b]));
          ctx.stroke();
        }
      }
    }
    const c = data.closest[f];
    dcSoFar = closestUpTo(time);
    document.getElementById("readout").textContent =
      `t = ${time.toFixed(2)} / ${duration.toFixed(2)} s` +
      (c ? `   closest pair now: drones ${c[0] + 1} and ${c[1] + 1}, ${c[2].toFixed(3)} m` : "") +
      (isFinite(dcSoFar) ? `   D_C so far: ${dcSoFar.toFixed(3)} m` : "");
    document.getElementById("slider").value = String(Math.round(1000 * time / Math.max(duration, 1e-9)));
  }

  function tick(now) {
    if (!playing) { last = null; return; }
    if (last !== null) time = Math.min(duration, time + (now - last) / 1000 * speed);
    last = now;
    draw();
    if (time >= duration) { playing = false; setButton(); return; }
    requestAnimationFrame(tick);
  }
  function setButton() { document.getElementById("play").textContent = playing ? "Pause" : "Play"; }

  const player = {
    get duration() { return duration; },
    get time() { return time; },
    get frames() { return frameCount; },
    play() { if (!playing) { if (time >= duration) time = 0; playing = true; setButton(); requestAnimationFrame(tick); } },
    pause() { playing = false; setButton(); },
    seek(t) { time = Math.max(0, Math.min(duration, Number(t))); draw(); },
    setSpeed(s) { speed = Number(s); },
    // Every drone of the scenario in drone order, metres; null for failed ones.
    positions() {
      const out = new Array(N).fill(null);
      for (let j = 0; j < M; j++) {
        const q = at(j, time, [0, 0, 0]);
        if (q) out[data.flown[j]] = [q[0], q[1], q[2]];
      }
      return out;
    },
  };
  window.regroupPlayer = player;

  document.getElementById("title").textContent = `${data.title}: ${M} drones flown, ${N - M} failed before the flight`;
  document.getElementById("accuracy").textContent =
    `Positions kept at ${(1 / data.frame_dt).toFixed(0)} frames/s to the centimetre (largest error ${(data.max_error_m * 100).toFixed(2)} cm), linear between frames.`;
  const marks = document.getElementById("marks");
  for (const t of data.replans) {
    const m = document.createElement("div");
    m.className = "mark"; m.style.left = `${(640 * t / Math.max(duration, 1e-9)).toFixed(1)}px`;
    m.title = `replan at t = ${t.toFixed(2)} s`; marks.appendChild(m);
  }
  document.getElementById("play").onclick = () => (playing ? player.pause() : player.play());
  document.getElementById("speed").onchange = (e) => player.setSpeed(e.target.value);
  document.getElementById("trails").onchange = (e) => { trails = e.target.checked; draw(); };
  document.getElementById("slider").oninput = (e) => player.seek(duration * Number(e.target.value) / 1000);
  draw();

  // For tests without a driver: `#seek=T` seeks to T and writes the state into #regroup-selftest.
  const m = /seek=([0-9.]+)/.exec(location.hash);
  if (m) {
    player.seek(parseFloat(m[1]));
    const out = document.getElementById("regroup-selftest");
    out.textContent = JSON.stringify({ time: player.time, duration, positions: player.positions(), dc: dcSoFar });
  }
})();
