// The explorer page's code (written into each explorer.html by wr_jax/explore.py, after plotly.js).
// Reads the dataset JSON in #wr-data and builds: curves (one per checked combination of the
// categorical axes, a slider for every other numeric axis), a heat map over any two axes, and
// for sampled designs parallel coordinates with brushing and a table; clicking a point shows
// its values, the command that renders it and its film where one exists.
"use strict";
(function () {
  const D = JSON.parse(document.getElementById("wr-data").textContent);
  const app = document.getElementById("app");
  const axes = D.axes, byName = Object.fromEntries(D.vars.map((v) => [v.name, v]));
  const axisByName = Object.fromEntries(axes.map((a) => [a.name, a]));
  const npts = D.sampled ? axes[0].values.length : axes.reduce((n, a) => n * a.values.length, 1);
  const strides = [];  // C order over the point axes (grids)
  if (!D.sampled) { let s = 1; for (let i = axes.length - 1; i >= 0; i--) { strides[i] = s; s *= axes[i].values.length; } }
  const fmt = (v) => (v === null || v === undefined ? "–" : typeof v === "number" ? (Number.isInteger(v) ? String(v) : v.toPrecision(4)) : String(v));
  const unit = (u) => (u && u !== "1" ? " " + u : "");
  const titled = (name, u) => (u && u !== "1" ? `${name} (${u})` : name);
  // inertia-like axes (all positive, spanning > 20x) are drawn on log scales
  const isLog = (a) => a.numeric && a.values.every((q) => q > 0) && Math.max(...a.values) / Math.min(...a.values) > 20;
  const numericVars = D.vars.filter((v) => !v.name.startsWith("reason"));

  function el(tag, attrs, ...kids) {
    const e = document.createElement(tag);
    for (const [k, v] of Object.entries(attrs || {})) { if (k === "text") e.textContent = v; else e.setAttribute(k, v); }
    for (const k of kids) e.append(k);
    return e;
  }
  function select(id, options, value, onchange) {
    const s = el("select", { id });
    for (const o of options) s.append(el("option", { value: o, text: o }));
    s.value = value; s.addEventListener("change", onchange);
    return s;
  }
  function coords(flat) {  // point index -> {axis: value}
    const out = {};
    axes.forEach((a, i) => { out[a.name] = D.sampled ? a.values[flat] : a.values[Math.floor(flat / strides[i]) % a.values.length]; });
    return out;
  }
  function label(v, value) { return v.flags && value !== null && v.flags[value] !== undefined ? v.flags[value] : fmt(value); }

  // --- the point panel -----------------------------------------------------------------------
  const point = el("div", { id: "point" }, el("p", { text: "Click a point (a curve's marker, a map cell or a table row) for its values and film." }));
  function showPoint(flat) {
    const c = coords(flat);
    point.replaceChildren();
    point.append(el("p", { text: Object.entries(c).map(([k, v]) => `${k} = ${fmt(v)}${unit(axisByName[k].units)}`).join(", ") }));
    const t = el("table", { id: "point-values" });
    for (const v of numericVars) t.append(el("tr", {}, el("td", { text: v.name }), el("td", { text: label(v, v.data[flat]) + unit(v.units) })));
    point.append(t);
    const at = Object.entries(c).map(([k, v]) => `${k}=${v}`).join(" ");
    point.append(el("p", { text: "Render this point: " }, el("code", { id: "render-command", text: `wr-jax render ${D.config_ref} --at ${at}` })));
    const film = D.films[flat];
    if (film) point.append(el("video", { id: "film", src: film, controls: "", width: "480" }));
    else point.append(el("p", { text: "No film of this point beside the dataset: the command above makes one in films/, which the next explorer shows." }));
  }

  // --- curves ---------------------------------------------------------------------------------
  function curvesSection() {
    const sec = el("section", { id: "curves-section" }, el("h2", { text: "Curves" }));
    app.append(sec);  // in the page before the first draw, so the plot takes the page's width
    const ctl = el("div", { class: "controls" }), extra = el("div", { class: "controls" });
    const plot = el("div", { id: "curves", class: "plot" });
    sec.append(ctl, extra, plot);
    const numAxes = axes.filter((a) => a.numeric).map((a) => a.name);
    const state = { y: byName[D.defaults[0]] ? D.defaults[0] : numericVars[0].name,
                    x: numAxes.includes(D.defaults[1]) ? D.defaults[1] : numAxes[0], slider: {}, checked: {} };
    const spans = {};  // the value shown beside each slider
    ctl.append(el("label", { text: "variable " }, select("curve-var", numericVars.map((v) => v.name), state.y, (e) => { state.y = e.target.value; draw(); })));
    ctl.append(el("label", { text: "against " }, select("curve-x", numAxes, state.x, (e) => { state.x = e.target.value; build(); })));
    function build() {
      extra.replaceChildren();
      for (const a of axes) {
        if (a.name === state.x) continue;
        if (a.numeric) {
          if (!(a.name in state.slider)) state.slider[a.name] = Math.floor((a.values.length - 1) / 2);
          const out = el("span", { id: `slider-${a.name}-value` });
          spans[a.name] = out;
          const r = el("input", { type: "range", id: `slider-${a.name}`, min: 0, max: a.values.length - 1, step: 1, value: state.slider[a.name] });
          r.addEventListener("input", () => { state.slider[a.name] = +r.value; draw(); });
          extra.append(el("label", { text: `${a.name} ` }, r, out));
        } else {
          if (!(a.name in state.checked)) state.checked[a.name] = new Set(a.values);
          const box = el("span", {}, el("span", { text: `${a.name}: ` }));
          for (const v of a.values) {
            const c = el("input", { type: "checkbox", id: `toggle-${a.name}-${v}` });
            c.checked = state.checked[a.name].has(v);
            c.addEventListener("change", () => { if (c.checked) state.checked[a.name].add(v); else state.checked[a.name].delete(v); draw(); });
            box.append(el("label", {}, c, ` ${v} `));
          }
          extra.append(box);
        }
      }
      draw();
    }
    function draw() {
      const v = byName[state.y], xi = axes.findIndex((a) => a.name === state.x), xa = axes[xi];
      let combos = [{}];  // one curve per checked combination of the categorical axes
      for (const a of axes) {
        if (a.numeric || a.name === state.x) continue;
        combos = combos.flatMap((c) => a.values.filter((val) => state.checked[a.name].has(val)).map((val) => ({ ...c, [a.name]: val })));
      }
      const traces = combos.map((combo) => {
        let base = 0;
        axes.forEach((a, i) => {
          if (i === xi) return;
          const k = a.numeric ? state.slider[a.name] : a.values.indexOf(combo[a.name]);
          base += k * strides[i];
        });
        const idx = xa.values.map((_, k) => base + k * strides[xi]);
        const name = Object.values(combo).join(", ") || v.name;
        return { type: "scatter", mode: "lines+markers", name, x: xa.values, y: idx.map((i) => v.data[i]), customdata: idx,
                 hovertemplate: `<b>${name}</b><br>${xa.name} = %{x:.4~g}${unit(xa.units)}<br>${v.name} = %{y:.4~g}${unit(v.units)}<extra></extra>` };
      });
      const fixed = axes.filter((a) => a.numeric && a.name !== state.x).map((a) => `${a.name} = ${fmt(a.values[state.slider[a.name]])}${unit(a.units)}`);
      for (const a of axes) if (a.numeric && a.name !== state.x) spans[a.name].textContent = ` ${fmt(a.values[state.slider[a.name]])}${unit(a.units)}`;
      if (state.y === "lift" && D.weight !== null) {
        traces.push({ type: "scatter", mode: "lines", name: "weight", meta: "reference", x: [xa.values[0], xa.values[xa.values.length - 1]],
                      y: [D.weight, D.weight], line: { dash: "dash", color: "black" }, hovertemplate: `weight = %{y:.4~g} N<extra></extra>` });
      }
      Plotly.react(plot, traces, { title: { text: `${v.name} against ${xa.name}` + (fixed.length ? ` at ${fixed.join(", ")}` : "") },
        xaxis: { title: { text: titled(xa.name, xa.units) }, type: isLog(xa) ? "log" : "linear" },
        yaxis: { title: { text: titled(v.name, v.units) } }, margin: { t: 50 }, hovermode: "closest" });
    }
    build();
    plot.on("plotly_click", (ev) => { const p = ev.points[0]; if (p.customdata !== undefined) showPoint(p.customdata); });
  }

  // --- heat map -------------------------------------------------------------------------------
  function mapSection() {
    const sec = el("section", { id: "map-section" }, el("h2", { text: "Map over two axes" }));
    app.append(sec);
    const ctl = el("div", { class: "controls" }), extra = el("div", { class: "controls" });
    const plot = el("div", { id: "map", class: "plot" });
    sec.append(ctl, extra, plot);
    const names = axes.map((a) => a.name);
    const pick = (want, other) => (names.includes(want) && want !== other ? want : names.find((n) => n !== other));
    const state = { v: byName[D.defaults[2]] ? D.defaults[2] : numericVars[0].name, fixed: {} };
    state.x = pick(D.defaults[3], null); state.y = pick(D.defaults[4], state.x);
    ctl.append(el("label", { text: "variable " }, select("map-var", numericVars.map((v) => v.name), state.v, (e) => { state.v = e.target.value; draw(); })));
    const xSel = select("map-x", names, state.x, (e) => { state.x = e.target.value; if (state.y === state.x) state.y = pick(null, state.x); build(); });
    const ySel = select("map-y", names, state.y, (e) => { state.y = e.target.value; if (state.y === state.x) state.x = pick(null, state.y); build(); });
    ctl.append(el("label", { text: "x " }, xSel), el("label", { text: "y " }, ySel));
    function build() {
      extra.replaceChildren();
      for (const a of axes) {
        if (a.name === state.x || a.name === state.y) continue;
        if (!(a.name in state.fixed)) state.fixed[a.name] = 0;
        const s = select(`map-at-${a.name}`, a.values.map(String), String(a.values[state.fixed[a.name]]), (e) => { state.fixed[a.name] = a.values.map(String).indexOf(e.target.value); draw(); });
        extra.append(el("label", { text: `${a.name} ` }, s));
      }
      xSel.value = state.x; ySel.value = state.y;
      draw();
    }
    function draw() {
      const v = byName[state.v], xi = names.indexOf(state.x), yi = names.indexOf(state.y), xa = axes[xi], ya = axes[yi];
      let base = 0;
      axes.forEach((a, i) => { if (i !== xi && i !== yi) base += state.fixed[a.name] * strides[i]; });
      const idx = ya.values.map((_, j) => xa.values.map((_, i) => base + i * strides[xi] + j * strides[yi]));
      const z = idx.map((row) => row.map((k) => v.data[k]));
      const place = (a) => (!a.numeric ? a.values.map(String) : isLog(a) ? a.values.map(Math.log10) : a.values);
      const axis = (a) => (!a.numeric ? { title: { text: titled(a.name, a.units) }, type: "category" }
        : isLog(a) ? { title: { text: titled(a.name, a.units) + ", log scale" }, tickvals: a.values.map(Math.log10), ticktext: a.values.map(fmt) }
        : { title: { text: titled(a.name, a.units) } });
      const where = (k) => { const c = coords(k); return `${xa.name} = ${fmt(c[xa.name])}${unit(xa.units)}<br>${ya.name} = ${fmt(c[ya.name])}${unit(ya.units)}`; };
      const trace = { type: "heatmap", x: place(xa), y: place(ya), z, customdata: idx, text: idx.map((row) => row.map(where)),
                      hovertemplate: `%{text}<br>${v.name} = %{z:.4~g}${unit(v.units)}<extra></extra>`, colorbar: { title: { text: titled(v.name, v.units) } } };
      if (v.flags) {  // coded outcome: one colour per class, named on the colour bar
        const codes = Object.keys(v.flags).map(Number), n = codes.length, palette = ["#2ca02c", "#d62728", "#1f77b4", "#7f7f7f", "#ff7f0e", "#9467bd"];
        trace.zmin = Math.min(...codes) - 0.5; trace.zmax = Math.max(...codes) + 0.5;
        trace.colorscale = codes.flatMap((c, i) => [[i / n, palette[i % 6]], [(i + 1) / n, palette[i % 6]]]);
        trace.colorbar.tickvals = codes; trace.colorbar.ticktext = codes.map((c) => v.flags[c]);
        trace.text = idx.map((row) => row.map((k) => `${where(k)}<br>${v.name} = ${label(v, v.data[k])}`));
        trace.hovertemplate = "%{text}<extra></extra>";
      }
      const traces = [trace];
      if (D.boundary && xa.name === "frequency" && isLog(ya) && ya.name.includes("inertia")) {
        traces.push({ type: "scatter", mode: "lines+markers", name: D.boundary.name, meta: "reference", x: D.boundary.x,
                      y: D.boundary.y.map((q) => (q === null ? null : Math.log10(q))), customdata: D.boundary.y, line: { color: "white", width: 3 },
                      hovertemplate: `pendulum bound %{customdata:.3~g} kg m^2<extra></extra>` });
      }
      const layout = { title: { text: `${v.name} over ${xa.name} x ${ya.name}` }, xaxis: axis(xa), yaxis: axis(ya), margin: { t: 50 },
                       showlegend: traces.length > 1, legend: { x: 0, y: 1.12, orientation: "h" } };
      Plotly.react(plot, traces, layout);
    }
    build();
    plot.on("plotly_click", (ev) => { const p = ev.points[0]; if (p.data.type === "heatmap") showPoint(p.data.customdata[p.pointIndex[0]][p.pointIndex[1]]); });
  }

  // --- sampled designs: parallel coordinates, brushing, a table ---------------------------------
  function samplesSection() {
    const sec = el("section", { id: "samples-section" }, el("h2", { text: "Sampled design" }));
    app.append(sec);
    const plot = el("div", { id: "parcoords", class: "plot" }), count = el("p", { id: "selected-count" });
    const table = el("table", { id: "selected" });
    sec.append(plot, count, table);
    const prefer = { fixed: ["lift", "thrust", "lift_max", "motor_power[front]", "motor_power[rear]", "roll_moment_max"],
                     vertical: ["steady_height", "oscillation", "settle_time", "min_height"],
                     roll: ["roll_amplitude", "roll_max", "height_mean", "capsize_time"],
                     pitch: ["failure_time", "pitch_max", "pitch_mean", "height_mean"],
                     free: ["forward_speed", "failure_time", "pitch_max", "height_mean"] }[D.experiment] || [];
    const outputs = prefer.filter((n) => byName[n]).map((n) => byName[n]);
    if (!outputs.length) outputs.push(...D.vars.filter((v) => !v.flags && v.name !== "valid").slice(0, 6));
    const dims = axes.map((a) => a.numeric ? { label: titled(a.name, a.units), values: a.values }
      : { label: a.name, values: a.values.map((v) => [...new Set(a.values)].indexOf(v)), tickvals: [...new Set(a.values)].map((_, i) => i), ticktext: [...new Set(a.values)] })
      .concat(outputs.map((v) => ({ label: titled(v.name, v.units), values: v.data.map((q) => (q === null ? NaN : q)) })));
    const colour = byName[D.defaults[0]] || outputs[0];
    Plotly.react(plot, [{ type: "parcoords", dimensions: dims, line: { color: colour.data.map((q) => (q === null ? NaN : q)), colorscale: "Viridis", showscale: true,
                                                                        colorbar: { title: { text: titled(colour.name, colour.units) } } } }],
                 { margin: { t: 40, l: 60, r: 60 } });
    function refresh() {
      const cons = (plot.data[0].dimensions || []).map((d) => d.constraintrange);
      const sel = [];
      for (let i = 0; i < npts; i++) {
        let ok = true;
        dims.forEach((d, k) => {
          const r = cons[k]; if (!r || !ok) return;
          const ranges = Array.isArray(r[0]) ? r : [r], q = d.values[i];
          ok = ranges.some(([lo, hi]) => q >= lo && q <= hi);
        });
        if (ok) sel.push(i);
      }
      count.textContent = `${sel.length} of ${npts} samples selected (drag along an axis to brush; click a row for the point)`;
      table.replaceChildren(el("tr", {}, ...dims.map((d) => el("th", { text: d.label }))));
      for (const i of sel.slice(0, 200)) {
        const row = el("tr", { "data-point": i }, ...dims.map((d) => el("td", { text: d.ticktext ? d.ticktext[d.values[i]] : fmt(d.values[i]) })));
        row.addEventListener("click", () => showPoint(i));
        table.append(row);
      }
    }
    plot.on("plotly_restyle", refresh);
    refresh();
  }

  if (!axes.length) {  // a config with no sweep: its one point
    app.append(el("p", { text: `${D.experiment} experiment, a single point (the config sweeps no axis).` }));
  } else {
    app.append(el("p", { text: `${D.experiment} experiment, ${npts} ${D.sampled ? "samples" : "grid points"} over ${axes.map((a) => a.name).join(", ")}. ` +
                                "Hover for values; click a legend entry to hide a curve." }));
    if (D.sampled) samplesSection();
    else { curvesSection(); if (axes.length >= 2) mapSection(); }
  }
  app.append(el("h2", { text: "Point" }), point);
  if (!axes.length) showPoint(0);
})();
