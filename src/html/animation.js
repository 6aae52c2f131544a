"use strict";
// The motion of report.html: draws the scene of the animation data at the slider's time,
// interpolating linearly between its instants; play runs it in real time, looping.
// `window.predynReport` lets a test read and set the state of the page.
(function () {
  const errors = [];
  window.addEventListener("error", (e) => errors.push(String(e.message)));
  const data = JSON.parse(document.getElementById("animation-data").textContent);
  const svg = document.getElementById("scene");
  const slider = document.getElementById("slider");
  const play = document.getElementById("play");
  const timeLabel = document.getElementById("time");
  const ns = "http://www.w3.org/2000/svg";
  const t0 = data.time[0];
  const t1 = data.time[data.time.length - 1];

  // The extent of everything drawn, with equal scaling in x and y (y up).
  let xs = [], ys = [];
  const extend = (p) => { xs.push(p[0]); ys.push(p[1]); };
  data.background.forEach((l) => l.points.forEach(extend));
  data.frames.forEach((f) => {
    f.lines.forEach((l) => l.forEach(extend));
    f.rects.forEach((r) => { extend([r[0], r[2]]); extend([r[1], r[3]]); });
  });
  const pad = 0.08;
  const x0 = Math.min(...xs) - pad, x1 = Math.max(...xs) + pad;
  const y0 = Math.min(...ys) - pad, y1 = Math.max(...ys) + pad;
  const width = svg.width.baseVal.value, height = svg.height.baseVal.value;
  const scale = Math.min(width / (x1 - x0), height / (y1 - y0));
  const px = (p) => [(p[0] - x0) * scale, height - (p[1] - y0) * scale];

  function element(name, attrs) {
    const e = document.createElementNS(ns, name);
    for (const k in attrs) e.setAttribute(k, attrs[k]);
    return e;
  }
  function polyline(points, style) {
    return element("polyline", {
      points: points.map((p) => px(p).join(",")).join(" "),
      stroke: style.stroke, "stroke-width": style.width, fill: style.fill,
      "stroke-linejoin": "round", "stroke-linecap": "round",
    });
  }
  function rect(r, style) {
    const a = px([r[0], r[3]]), b = px([r[1], r[2]]);
    return element("rect", {
      x: a[0], y: a[1], width: b[0] - a[0], height: b[1] - a[1],
      stroke: style.stroke, "stroke-width": style.width, fill: style.fill,
    });
  }
  const background = element("g", {});
  data.background.forEach((l) => background.appendChild(polyline(l.points, l.style)));
  svg.appendChild(background);
  const layer = element("g", { id: "frame" });
  svg.appendChild(layer);

  // Index k and weight w of time t between instants k and k + 1.
  function locate(t) {
    const n = data.time.length;
    let k = 0;
    while (k < n - 2 && data.time[k + 1] < t) k++;
    const h = data.time[k + 1] - data.time[k];
    const w = Math.min(1, Math.max(0, (t - data.time[k]) / h));
    return [k, w];
  }
  const mix = (a, b, w) => a + w * (b - a);
  const mixPoint = (p, q, w) => [mix(p[0], q[0], w), mix(p[1], q[1], w)];

  let current = t0;
  function show(t) {
    current = Math.min(t1, Math.max(t0, t));
    const [k, w] = locate(current);
    const a = data.frames[k], b = data.frames[k + 1];
    layer.replaceChildren();
    a.rects.forEach((r, i) => {
      layer.appendChild(rect(r.map((v, j) => mix(v, b.rects[i][j], w)), data.rect_styles[i]));
    });
    a.lines.forEach((l, i) => {
      const pts = l.map((p, j) => mixPoint(p, b.lines[i][j], w));
      layer.appendChild(polyline(pts, data.line_styles[i]));
    });
    data.quantities.forEach((q, i) => {
      // A value the problem could not define there (serialised as null) shows as such.
      const defined = q.values[k] !== null && q.values[k + 1] !== null;
      const v = defined ? mix(q.values[k], q.values[k + 1], w) : NaN;
      document.getElementById("q" + i).textContent = defined ? v.toFixed(4) : "undefined";
      const range = document.getElementById("q" + i + "-range");
      if (q.allowed) {
        const inside = v >= q.allowed[0] && v <= q.allowed[1];
        range.textContent = (inside ? "inside " : "OUTSIDE ") +
          "[" + q.allowed[0] + ", " + q.allowed[1] + "]";
        range.className = inside ? "pass" : "fail";
      }
    });
    timeLabel.textContent = current.toFixed(3);
    slider.value = current;
  }

  let playing = false, started = 0, from = t0;
  function frame(now) {
    if (!playing) return;
    let t = from + (now - started) / 1000;
    if (t > t1) { from = t0; started = now; t = t0; }
    show(t);
    requestAnimationFrame(frame);
  }
  function setPlaying(on) {
    playing = on;
    play.textContent = on ? "pause" : "play";
    if (on) {
      from = current >= t1 ? t0 : current;
      started = performance.now();
      requestAnimationFrame(frame);
    }
  }
  play.addEventListener("click", () => setPlaying(!playing));
  slider.addEventListener("input", () => { setPlaying(false); show(Number(slider.value)); });
  // A link to report.html#t=0.6 opens the motion at that instant.
  const start = /^#t=([0-9.]+)$/.exec(window.location.hash);
  show(start ? Number(start[1]) : t0);

  window.predynReport = {
    errors,
    time: () => current,
    playing: () => playing,
    quantity: (i) => document.getElementById("q" + i).textContent,
  };
})();
