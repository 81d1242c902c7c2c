"use strict";
// The map: vehicles, targets and the BS at their latitude and longitude, north up, on a
// lat/lon grid with a scale bar, over an optional tile layer (a {z}/{x}/{y} URL template
// the service names; none by default, so that the page loads nothing from elsewhere).
// Web Mercator, the projection of slippy-map tiles: (u, v) in [0, 1], v growing southward.
const GeoMap = (() => {
  const NS = "http://www.w3.org/2000/svg";
  const [W, H, PAD] = [520, 400, 34];
  const EARTH_M = 40075016.686;  // the equator's length, m (WGS 84)
  const MIN_SPAN_M = 120;        // the map shows at least this much ground
  const MAX_TILES = 120;
  const views = new WeakMap();   // svg -> its frame, kept while everything still fits

  function el(name, attrs, parent) {
    const node = document.createElementNS(NS, name);
    for (const [k, v] of Object.entries(attrs)) node.setAttribute(k, v);
    if (parent) parent.appendChild(node);
    return node;
  }

  const rad = (d) => (d * Math.PI) / 180;
  const project = ([lat, lon]) => [(lon + 180) / 360,
    (1 - Math.log(Math.tan(rad(lat)) + 1 / Math.cos(rad(lat))) / Math.PI) / 2];
  const latOf = (v) => (Math.atan(Math.sinh(Math.PI * (1 - 2 * v))) * 180) / Math.PI;
  const lonOf = (u) => u * 360 - 180;
  const usable = (p) => p && p.length >= 2 && p[0] !== null && p[1] !== null;

  // A frame (centre uc, vc; s pixels per world unit) holding every point; the previous one
  // while it still holds them and is not over three times too large, so the map keeps still.
  function frameFor(svg, points) {
    const us = points.map((p) => p[0]), vs = points.map((p) => p[1]);
    const [u0, u1, v0, v1] = [Math.min(...us), Math.max(...us), Math.min(...vs), Math.max(...vs)];
    const latMid = latOf((v0 + v1) / 2);
    const minSpan = MIN_SPAN_M / (EARTH_M * Math.cos(rad(latMid)));
    const spanU = Math.max(u1 - u0, minSpan), spanV = Math.max(v1 - v0, minSpan);
    const old = views.get(svg);
    if (old) {
      const [hw, hh] = [(W / 2 - PAD) / old.s, (H / 2 - PAD) / old.s];
      const inside = u0 >= old.uc - hw && u1 <= old.uc + hw && v0 >= old.vc - hh && v1 <= old.vc + hh;
      if (inside && Math.max(spanU / (2 * hw), spanV / (2 * hh)) > 1 / 3) return old;
    }
    const s = Math.min((W - 2 * PAD) / (spanU * 1.3), (H - 2 * PAD) / (spanV * 1.3));
    const frame = { uc: (u0 + u1) / 2, vc: (v0 + v1) / 2, s };
    views.set(svg, frame);
    return frame;
  }

  function niceStep(span, count) {
    const raw = span / count;
    const mag = Math.pow(10, Math.floor(Math.log10(raw)));
    return [1, 2, 5, 10].map((m) => m * mag).find((x) => x >= raw);
  }

  function gridTicks(lo, hi, count) {
    const step = niceStep(hi - lo, count);
    const digits = Math.max(0, -Math.floor(Math.log10(step) + 1e-9));
    const out = [];
    for (let t = Math.ceil(lo / step) * step; t <= hi; t += step) out.push([t, t.toFixed(digits)]);
    return out;
  }

  function tiles(layer, f, template) {
    const z = Math.max(0, Math.min(19, Math.round(Math.log2(f.s / 256))));
    const n = Math.pow(2, z), size = f.s / n;
    const [ua, ub] = [f.uAt(0), f.uAt(W)], [va, vb] = [f.vAt(0), f.vAt(H)];
    const xs = [Math.floor(ua * n), Math.floor(ub * n)], ys = [Math.floor(va * n), Math.floor(vb * n)];
    if ((xs[1] - xs[0] + 1) * (ys[1] - ys[0] + 1) > MAX_TILES) return;
    for (let tx = xs[0]; tx <= xs[1]; tx++) {
      for (let ty = Math.max(ys[0], 0); ty <= Math.min(ys[1], n - 1); ty++) {
        const wrapped = ((tx % n) + n) % n;
        const href = template.replaceAll("{z}", z).replaceAll("{x}", wrapped).replaceAll("{y}", ty);
        el("image", { class: "tile", href, "data-z": z, "data-x": wrapped, "data-y": ty,
          x: f.x(tx / n), y: f.y(ty / n), width: size + 0.5, height: size + 0.5,
          preserveAspectRatio: "none" }, layer);
      }
    }
  }

  function grid(svg, f) {
    const [latTop, latBottom] = [latOf(f.vAt(PAD)), latOf(f.vAt(H - PAD))];
    const [lonLeft, lonRight] = [lonOf(f.uAt(PAD)), lonOf(f.uAt(W - PAD))];
    for (const [lon, text] of gridTicks(lonLeft, lonRight, 4)) {
      const x = f.x((lon + 180) / 360);
      el("line", { class: "grid", x1: x, x2: x, y1: PAD, y2: H - PAD }, svg);
      el("text", { class: "axis-label", x, y: H - PAD + 12, "text-anchor": "middle" },
        svg).textContent = `${text}°`;
    }
    for (const [lat, text] of gridTicks(latBottom, latTop, 4)) {
      const y = f.y(project([lat, 0])[1]);
      el("line", { class: "grid", x1: PAD, x2: W - PAD, y1: y, y2: y }, svg);
      el("text", { class: "axis-label", x: PAD - 3, y: y - 3, "text-anchor": "end",
        transform: `rotate(-90 ${PAD - 3} ${y - 3})` }, svg).textContent = `${text}°`;
    }
    el("text", { class: "axis-label", x: W - PAD, y: H - 4, "text-anchor": "end" },
      svg).textContent = "longitude (deg, east +)";
    el("text", { class: "axis-label", x: 4, y: 12 }, svg).textContent = "latitude (deg, north +)";
  }

  function scaleBar(svg, f) {
    const metresPerPixel = (EARTH_M * Math.cos(rad(latOf(f.vc)))) / f.s;
    const wanted = (metresPerPixel * (W - 2 * PAD)) / 4;  // about a quarter of the map
    const mag = Math.pow(10, Math.floor(Math.log10(wanted)));
    const metres = [5, 2, 1].map((m) => m * mag).find((x) => x <= wanted);
    const length = metres / metresPerPixel, [x0, y0] = [PAD + 8, H - PAD - 10];
    const bar = el("g", { class: "scale-bar", "data-metres": metres, "data-pixels": length.toFixed(2) }, svg);
    el("path", { d: `M${x0},${y0 - 4}V${y0}H${x0 + length}V${y0 - 4}` }, bar);
    el("text", { x: x0 + length / 2, y: y0 - 6, "text-anchor": "middle" }, bar).textContent =
      metres >= 1000 ? `${metres / 1000} km` : `${metres} m`;
  }

  function northArrow(svg) {
    const [x, y] = [W - PAD - 12, PAD + 6];
    const g = el("g", { class: "north" }, svg);
    el("path", { d: `M${x},${y}l-6,16l6,-4l6,4z` }, g);
    el("text", { x, y: y + 28, "text-anchor": "middle" }, g).textContent = "N";
  }

  function dataset(p) {
    return { "data-lat": p[0], "data-lon": p[1], "data-alt": p.length > 2 ? p[2] : "" };
  }

  // scene = {bs: [lat, lon, alt], vehicles: [{id, geodetic, phase, height_m, trail: [[lat,
  // lon]...]}], targets: [{truth: [[lat, lon, alt] or null...], estimate: [...]}], tracks:
  // [{label, existence, trail: [[lat, lon, alt]...]}]}; tileUrl or null.
  function draw(svg, scene, tileUrl) {
    const tracks = scene.tracks || [];
    const points = [scene.bs, ...scene.vehicles.flatMap((v) => [...v.trail, v.geodetic]),
      ...scene.targets.flatMap((t) => [...t.truth, ...t.estimate]),
      ...tracks.flatMap((t) => t.trail)].filter(usable).map(project);
    svg.replaceChildren();
    if (!points.length) return;
    const fr = frameFor(svg, points);
    const f = { ...fr, x: (u) => W / 2 + (u - fr.uc) * fr.s, y: (v) => H / 2 + (v - fr.vc) * fr.s,
      uAt: (x) => fr.uc + (x - W / 2) / fr.s, vAt: (y) => fr.vc + (y - H / 2) / fr.s };
    const at = (p) => { const [u, v] = project(p); return [f.x(u), f.y(v)]; };
    if (tileUrl) tiles(el("g", { class: "tiles" }, svg), f, tileUrl);
    grid(svg, f);
    const trail = (pts, cls) => {
      const ok = pts.filter(usable);
      if (ok.length > 1) {
        el("polyline", { class: `trail ${cls}`,
          points: ok.map((p) => at(p).map((c) => c.toFixed(1)).join(",")).join(" ") }, svg);
      }
    };
    scene.vehicles.forEach((v) => trail(v.trail, "uav-trail"));
    scene.targets.forEach((t) => { trail(t.truth, "truth-trail"); trail(t.estimate, "estimate-trail"); });
    tracks.forEach((t) => trail(t.trail, "track-trail"));
    if (usable(scene.bs)) {
      const [x, y] = at(scene.bs);
      el("rect", { class: "bs", ...dataset(scene.bs), x: x - 5, y: y - 5, width: 10, height: 10 },
        svg);
    }
    scene.targets.forEach((t, j) => {
      const truth = t.truth[t.truth.length - 1], est = t.estimate[t.estimate.length - 1];
      if (usable(truth)) {
        const [x, y] = at(truth);
        el("circle", { class: "truth", "data-target": j, ...dataset(truth), cx: x, cy: y, r: 5 },
          svg);
        el("text", { class: "axis-label", x: x + 7, y: y + 12 }, svg).textContent = `target ${j}`;
      }
      if (usable(est)) {
        const [x, y] = at(est);
        el("path", { class: "estimate", "data-target": j, ...dataset(est),
          d: `M${x - 5},${y - 5}L${x + 5},${y + 5}M${x - 5},${y + 5}L${x + 5},${y - 5}` }, svg);
      }
    });
    tracks.forEach((t) => {
      const now = t.trail[t.trail.length - 1];
      if (!usable(now)) return;
      const [x, y] = at(now);
      const existence = t.existence === null ? "?" : t.existence.toFixed(2);
      const marker = el("path", { class: "track", "data-label": t.label,
        "data-existence": t.existence, ...dataset(now),
        d: `M${x},${y - 6}L${x + 6},${y}L${x},${y + 6}L${x - 6},${y}Z` }, svg);
      el("title", {}, marker).textContent = `track ${t.label}: confirmed, existence ${existence}`;
      el("text", { class: "axis-label track-label", x: x + 8, y: y + 4 }, svg).textContent =
        `track ${t.label} (${existence})`;
    });
    scene.vehicles.forEach((v) => {
      if (!usable(v.geodetic)) return;
      const [x, y] = at(v.geodetic);
      const marker = el("circle", { class: `uav phase-${v.phase}`, "data-vehicle": v.id,
        "data-phase": v.phase, ...dataset(v.geodetic), cx: x, cy: y, r: 5 }, svg);
      const height = v.height_m === null || v.height_m === undefined ? "?" : v.height_m.toFixed(1);
      el("title", {}, marker).textContent = `UAV ${v.id}: ${v.phase}, ${height} m above take-off`;
      el("text", { class: "axis-label", x: x + 7, y: y - 6 }, svg).textContent = `UAV ${v.id}`;
    });
    scaleBar(svg, f);
    northArrow(svg);
  }

  return { draw, project };
})();
