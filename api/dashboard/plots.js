"use strict";
// SVG drawing for the dashboard: the side view (ENU m) and per-slot line charts; the map
// (lat/lon) is map.js. Vehicles and targets are numbered from 0, as the API numbers them.
const Plots = (() => {
  const NS = "http://www.w3.org/2000/svg";
  const PALETTE = ["#1f6fd1", "#2ca25f", "#8856a7", "#e6550d", "#3182bd", "#636363",
    "#31a354", "#756bb1", "#de2d26", "#6baed6", "#fd8d3c", "#74c476", "#9e9ac8", "#969696",
    "#fdae6b", "#a1d99b"];

  function el(name, attrs, parent) {
    const node = document.createElementNS(NS, name);
    for (const [k, v] of Object.entries(attrs)) node.setAttribute(k, v);
    if (parent) parent.appendChild(node);
    return node;
  }

  function clear(svg) { while (svg.firstChild) svg.removeChild(svg.firstChild); }

  function ticks(lo, hi, count) {
    const step0 = (hi - lo) / Math.max(count, 1);
    const mag = Math.pow(10, Math.floor(Math.log10(step0 || 1)));
    const step = [1, 2, 5, 10].map((m) => m * mag).find((s) => s >= step0) || step0;
    const out = [];
    for (let t = Math.ceil(lo / step) * step; t <= hi + 1e-9; t += step) out.push(+t.toFixed(10));
    return out;
  }

  function fmt(v) {
    const a = Math.abs(v);
    return a !== 0 && (a < 1e-2 || a >= 1e4) ? v.toExponential(0) : String(+v.toPrecision(3));
  }

  // A frame mapping data (u, v) into the SVG box; equal = same metres per pixel on both axes.
  function frame(us, vs, width, height, pad, equal) {
    let [u0, u1] = [Math.min(...us), Math.max(...us)];
    let [v0, v1] = [Math.min(...vs), Math.max(...vs)];
    if (u1 - u0 < 1e-9) { u0 -= 1; u1 += 1; }
    if (v1 - v0 < 1e-9) { v0 -= 1; v1 += 1; }
    const mu = (u1 - u0) * 0.06, mv = (v1 - v0) * 0.06;
    u0 -= mu; u1 += mu; v0 -= mv; v1 += mv;
    let su = (width - 2 * pad) / (u1 - u0), sv = (height - 2 * pad) / (v1 - v0);
    if (equal) {
      const s = Math.min(su, sv);
      const cu = (u0 + u1) / 2, cv = (v0 + v1) / 2;
      u0 = cu - (width - 2 * pad) / s / 2; u1 = cu + (width - 2 * pad) / s / 2;
      v0 = cv - (height - 2 * pad) / s / 2; v1 = cv + (height - 2 * pad) / s / 2;
      su = sv = s;
    }
    return { u0, u1, v0, v1, x: (u) => pad + (u - u0) * su, y: (v) => height - pad - (v - v0) * sv };
  }

  function grid(svg, f, width, height, pad, uLabel, vLabel, vFormat = fmt) {
    for (const t of ticks(f.u0, f.u1, 6)) {
      el("line", { class: "grid", x1: f.x(t), x2: f.x(t), y1: pad, y2: height - pad }, svg);
      el("text", { class: "axis-label", x: f.x(t), y: height - pad + 12, "text-anchor": "middle" },
        svg).textContent = fmt(t);
    }
    for (const t of ticks(f.v0, f.v1, 5)) {
      el("line", { class: "grid", x1: pad, x2: width - pad, y1: f.y(t), y2: f.y(t) }, svg);
      el("text", { class: "axis-label", x: pad - 3, y: f.y(t) + 3, "text-anchor": "end" },
        svg).textContent = vFormat(t);
    }
    el("text", { class: "axis-label", x: width - pad, y: height - 4, "text-anchor": "end" },
      svg).textContent = uLabel;
    el("text", { class: "axis-label", x: 4, y: pad - 8 }, svg).textContent = vLabel;
  }

  function path(points, f) {
    return points.map(([u, v]) => `${f.x(u).toFixed(1)},${f.y(v).toFixed(1)}`).join(" ");
  }

  // Scene from above (axes [0, 1]) or the side (axes [0, 2]). scene = {bs: [x,y,z],
  // uavTrails: [[[x,y,z]...] per UAV], targets: [{truth: [[x,y,z]...], estimate: [...]}
  // per target]}.
  function drawScene(svg, axes, scene) {
    const [W, H, pad] = [400, 300, 28];
    const [a, b] = axes;
    const pick = (p) => [p[a], p[b]];
    const known = (p) => p && p.every((c) => c !== null);
    const confirmed = scene.tracks || [];  // gm-phd: [{label, trail}]
    const targets = scene.targets.map((t) => ({ truth: t.truth.filter(known),
      inAir: known(t.truth[t.truth.length - 1]), estimate: t.estimate }));
    const all = [scene.bs, ...scene.uavTrails.flat(),
      ...targets.flatMap((t) => [...t.truth, ...t.estimate]),
      ...confirmed.flatMap((t) => t.trail)].filter(known);
    clear(svg);
    const f = frame(all.map((p) => p[a]), all.map((p) => p[b]), W, H, pad, true);
    grid(svg, f, W, H, pad, "xyz"[a] + " (m)", "xyz"[b] + " (m)");
    const trail = (pts, cls) => {
      if (pts.length > 1) el("polyline", { class: `trail ${cls}`, points: path(pts.map(pick), f) }, svg);
    };
    scene.uavTrails.forEach((t) => trail(t, "uav-trail"));
    targets.forEach((t) => {
      trail(t.truth, "truth-trail");
      trail(t.estimate, "estimate-trail");
    });
    confirmed.forEach((t) => trail(t.trail, "track-trail"));
    const [bx, by] = pick(scene.bs);
    el("rect", { class: "bs", x: f.x(bx) - 5, y: f.y(by) - 5, width: 10, height: 10 }, svg);
    scene.uavTrails.forEach((t, i) => {
      if (!t.length) return;
      const p = t[t.length - 1];
      const [u, v] = pick(p);
      el("circle", { class: "uav", "data-vehicle": i, "data-x": p[0], "data-y": p[1], "data-z": p[2],
        cx: f.x(u), cy: f.y(v), r: 5 }, svg);
      el("text", { class: "axis-label", x: f.x(u) + 7, y: f.y(v) - 6 }, svg).textContent = `UAV ${i}`;
    });
    const last = (pts) => pts[pts.length - 1];
    targets.forEach((t, j) => {
      if (t.inAir) {
        const [u, v] = pick(last(t.truth));
        el("circle", { class: "truth", "data-target": j, cx: f.x(u), cy: f.y(v), r: 5 }, svg);
        if (scene.targets.length > 1) {
          el("text", { class: "axis-label", x: f.x(u) + 7, y: f.y(v) + 12 }, svg).textContent = `target ${j}`;
        }
      }
      if (t.estimate.length) {
        const [u, v] = pick(last(t.estimate));
        const [x, y] = [f.x(u), f.y(v)];
        el("path", { class: "estimate", "data-target": j,
          d: `M${x - 5},${y - 5}L${x + 5},${y + 5}M${x - 5},${y + 5}L${x + 5},${y - 5}` }, svg);
      }
    });
    confirmed.forEach((t) => {
      const [u, v] = pick(last(t.trail));
      const [x, y] = [f.x(u), f.y(v)];
      el("path", { class: "track", "data-label": t.label,
        d: `M${x},${y - 6}L${x + 6},${y}L${x},${y + 6}L${x - 6},${y}Z` }, svg);
      el("text", { class: "axis-label", x: x + 8, y: y + 4 }, svg).textContent = `track ${t.label}`;
    });
  }

  // Line chart of series = [{name, points: [[slot, value]...]}]; log = log10 y axis;
  // refValue draws a dashed horizontal line (e.g. the SINR threshold).
  function drawChart(svg, series, { log = false, yLabel = "", refValue = null } = {}) {
    const [W, H, pad] = [400, 200, 34];
    const tf = (v) => (log ? Math.log10(v) : v);
    const usable = series.map((s) => ({ ...s, points: s.points.filter(([, v]) =>
      v !== null && Number.isFinite(v) && (!log || v > 0)).map(([t, v]) => [t, tf(v)]) }));
    const pts = usable.flatMap((s) => s.points);
    clear(svg);
    if (!pts.length) return;
    const vs = pts.map((p) => p[1]);
    if (refValue !== null) vs.push(tf(refValue));
    const f = frame(pts.map((p) => p[0]), vs, W, H, pad, false);
    grid(svg, f, W, H, pad, "slot", yLabel, log ? (t) => fmt(Math.pow(10, t)) : fmt);
    if (refValue !== null) {
      el("line", { class: "threshold", x1: pad, x2: W - pad, y1: f.y(tf(refValue)),
        y2: f.y(tf(refValue)) }, svg);
    }
    usable.forEach((s, i) => {
      el("polyline", { class: "series", "data-series": s.name, "data-points": s.points.length,
        stroke: PALETTE[i % PALETTE.length], points: path(s.points, f) }, svg);
      if (usable.length > 1 && s.points.length) {  // name each line at its latest point
        const [t, v] = s.points[s.points.length - 1];
        el("text", { class: "axis-label series-label", x: f.x(t) + 3, y: f.y(v) - 3,
          fill: PALETTE[i % PALETTE.length] }, svg).textContent = s.name;
      }
    });
  }

  return { drawScene, drawChart, PALETTE };
})();
