// ethobt monitor page: draws trace lines (docs/trace-format.md) of a live run or a replay.
// The layout comes from the server (ethobt/views/layout.py); the tree is drawn on a canvas, only the
// nodes in view, with less detail when zoomed out, so thousands of DBMs stay responsive.
// Every string from a trace reaches the page as text (el(), textContent), never as markup; the
// same values are also in DOM tables (#values), for screen readers and `--dump-dom`.
"use strict";

const COLW = 170, ROWH = 44, BOXW = 150, BOXH = 32;
const ORANGE = "#e8590c", LIT = "#d3f9d8", RELEASED = "#e7f5ff", IDLE = "#f1f3f5";
const SPEEDS = [0.5, 1, 2, 5, 10, 20, 50, 0];  // ticks per second; 0: as fast as it goes
const MAX_ROWS = 30, MAX_CHIPS = 80;

const $ = (id) => document.getElementById(id);
const S = {
  info: null, cur: null, switches: [], path: [], status: null,
  sbms: [],            // per SBM: {name, dbms, child, x, y, parents, collapsedSbm, collapsed, hidden, y0}
  view: {s: 1, ox: 20, oy: 10}, follow: true, dirty: true,
  matches: [], matchAt: -1, focus: null, drawn: [],
  replayTick: 0, playing: null, cache: new Map(), token: "", tables: [],
};
window.ethobtMonitor = S;

// ---------------------------------------------------------------- start
function el(tag, props = {}, ...kids) {  // an element; attributes and children as text only
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(props)) {
    if (k === "class") e.className = v;
    else if (k === "data") Object.assign(e.dataset, v);
    else if (k === "style") Object.assign(e.style, v);
    else e.setAttribute(k, String(v));
  }
  e.append(...kids.map((k) => (k instanceof Node ? k : String(k))));
  return e;
}

function send(url, body) {  // a state change: JSON, with the session's token (docs/monitor.md)
  return fetch(url, {method: "POST", body: JSON.stringify(body),
    headers: {"Content-Type": "application/json", "X-Ethobt-Token": S.token}});
}

async function start() {
  S.token = await (await fetch("/api/token")).text();
  let info = null;
  while (!info) {
    const r = await fetch("/api/info");
    if (r.ok) info = await r.json(); else await new Promise((ok) => setTimeout(ok, 200));
  }
  S.info = info;
  S.switches = info.switches || [];
  S.path = info.path || [];
  S.status = info.status || null;
  S.sbms = info.layout.map((l) => prepareSbm(l));
  layoutBands();
  $("title").textContent = `ethobt monitor: ${info.header.task}`;
  $("mode").textContent = info.mode;
  setupTree();
  setupTables();
  setupTimeline();
  if (info.mode === "replay") setupReplay(); else setupLive();
  for (const s of S.sbms) if (s.dbms.length > AUTO_VISIBLE) await collapseDeep(s);
  fit();
  requestAnimationFrame(frame);
}

function prepareSbm(l) {
  const parents = l.dbms.map(() => []);
  l.child.forEach((c, i) => { if (c >= 0) parents[c].push(i); });
  const depth = l.dbms.map(() => -1);  // links to the goal
  const at = (i) => (depth[i] >= 0 ? depth[i] : (depth[i] = l.child[i] < 0 ? 0 : 1 + at(l.child[i])));
  for (let i = l.dbms.length - 1; i >= 0; i--) at(i);  // a child comes later: shallow recursion
  return {...l, parents, depth, collapsedSbm: false, collapsed: new Set(), hidden: new Uint8Array(l.dbms.length), y0: 0};
}

async function relayout(s) {  // the server lays the SBM out again without its collapsed parts
  const r = await send("/api/layout", {sbm: s.name, collapsed: [...s.collapsed]});
  const l = await r.json();
  Object.assign(s, {x: l.x, y: l.y, rows: l.rows, columns: l.columns});
  l.x.forEach((v, i) => { s.hidden[i] = v === null ? 1 : 0; });
  layoutBands();
}

const AUTO_VISIBLE = 150;
async function collapseDeep(s) {  // show the nodes nearest the goal, about AUTO_VISIBLE of them
  let d = 0;
  const count = (k) => s.depth.filter((x) => x <= k).length;
  while (count(d + 1) <= AUTO_VISIBLE && d + 1 <= Math.max(...s.depth)) d++;
  s.collapsed = new Set(s.depth.map((x, i) => i).filter((i) => s.depth[i] === d && s.parents[i].length));
  await relayout(s);
}

function layoutBands() {
  let y = 0;
  for (const s of S.sbms) { s.y0 = y; y += 1 + (s.collapsedSbm ? 0 : s.rows) + 0.4; }
  S.height = y;
  S.width = Math.max(1, ...S.sbms.map((s) => s.columns));
  S.dirty = true;
}


const nodeX = (s, i) => 20 + s.x[i] * COLW;
const nodeY = (s, i) => (s.y0 + 1 + s.y[i]) * ROWH;

// ---------------------------------------------------------------- tick data
function dbmCols(name) { return S.cur ? S.cur.dbms[name] : null; }
function selectedPath(s) {
  const sel = S.cur && S.cur.selected;
  const out = new Set();
  if (!sel || sel.sbm !== s.name || sel.dbm == null) return out;
  let n = s.dbms.indexOf(sel.dbm);
  while (n >= 0) { out.add(n); n = s.child[n]; }
  return out;
}

function showTick(line) {
  S.cur = line;
  document.body.dataset.tick = line.tick;
  $("tick").textContent = line.tick;
  const sel = line.selected;
  $("selection").textContent = `${sel.sbm} / ${sel.dbm ?? "(explore)"} / ${sel.ap ?? "(learner)"} → ${
    Array.isArray(sel.action) ? "joints" : sel.action}  [${sel.reason}]`;
  drawBars();
  drawTables();
  if (S.follow) keepInView();
  S.dirty = true;
}

// ---------------------------------------------------------------- bars (HTML)
function bar(cls, v, max, left = 0) {
  const w = max > 0 ? Math.max(0, v) / max * 100 : 0, l = max > 0 ? left / max * 100 : 0;
  return el("div", {class: `bar ${cls}`, style: {left: `${l.toFixed(2)}%`, width: `${w.toFixed(2)}%`}});
}
const fmt = (v) => (typeof v !== "number" ? (v == null ? "–" : String(v)) : Math.abs(v) >= 100 ? v.toFixed(0) : v.toFixed(3));

function topRows(names, score, keep) {
  // all rows for a small SBM; for a large one the largest scores (those above 0), in that order
  const idx = names.map((_, i) => i);
  if (idx.length <= MAX_ROWS) return {rows: idx, more: 0};
  const ranked = idx.filter((i) => score(i) > 0 || i === keep).sort((a, b) => score(b) - score(a));
  const rows = ranked.slice(0, MAX_ROWS);
  if (keep >= 0 && !rows.includes(keep)) rows[rows.length - 1] = keep;
  return {rows, more: names.length - rows.length};
}

function row(selected, data, title, name, track, num) {
  return el("div", {class: selected ? "row selected" : "row", data, title},
    el("span", {class: "name"}, name), el("div", {class: "track"}, ...track), el("span", {class: "num"}, num));
}

function drawBars() {
  const t = S.cur, sel = t.selected, names = Object.keys(t.sbms);
  const maxS = Math.max(1e-9, ...names.map((n) => t.sbms[n].V));
  const sb = topRows(names, (i) => t.sbms[names[i]].V, names.indexOf(sel.sbm));
  const rows = sb.rows.map((i) => {
    const n = names[i], v = t.sbms[n];
    const terms = [bar("drives", v.drives, maxS), bar("perception", v.perception, maxS, Math.max(0, v.drives)),
      bar("effect", v.effect, maxS, Math.max(0, v.drives) + Math.max(0, v.perception))];
    return row(n === sel.sbm, {sbm: n}, `drives ${fmt(v.drives)} + perception ${fmt(v.perception)} + effect ${fmt(v.effect)}`,
      n, terms, fmt(v.V));
  });
  if (sb.more) rows.push(el("div", {class: "more"}, `… ${sb.more} more SBMs (only the largest above 0 are listed)`));
  $("sbm-bars").replaceChildren(...rows);

  const shown = S.focus && S.focus.sbm in t.dbms ? S.focus.sbm : sel.sbm;
  const s = S.sbms.find((x) => x.name === shown), cols = t.dbms[shown];
  $("dbm-sbm").textContent = shown;
  const maxV = Math.max(1e-9, ...cols.V, ...cols.V_hat);
  const chosen = shown === sel.sbm ? s.dbms.indexOf(sel.dbm) : -1;
  const db = topRows(s.dbms, (i) => cols.V[i] + cols.V_hat[i] * 1e-3, chosen);
  const dbms = db.rows.map((i) => row(i === chosen, {dbm: s.dbms[i]},
    `V ${fmt(cols.V[i])}, V̂ ${fmt(cols.V_hat[i])}, STEP ${cols.STEP[i]}, released ${cols.released[i]}`,
    s.dbms[i], [bar("v", cols.V[i], maxV), bar("hat", cols.V_hat[i], maxV)], fmt(cols.V[i])));
  if (db.more) dbms.push(el("div", {class: "more"}, `… ${db.more} more DBMs (only the largest V, V̂ above 0 are listed)`));
  $("dbm-bars").replaceChildren(...dbms);

  const sig = S.info.header.signals, vals = t.signals;
  const lit = sig.filter((_, i) => vals[i] > 0).length;
  $("pf-count").textContent = `(${lit} of ${sig.length} lit)`;
  const chips = sig.map((n, i) => [n, vals[i]]).filter(([, v]) => sig.length <= MAX_CHIPS || v > 0).slice(0, MAX_CHIPS);
  $("pfs").replaceChildren(...chips.map(([n, v]) => el("span", {class: v > 0 ? "lit" : "", title: fmt(v)}, n)));
}

// ---------------------------------------------------------------- tables (DOM text)
function setupTables() {  // one table for the SBMs, one per SBM for its DBMs: built once, then only their text changes
  $("tables").onclick = () => { const on = $("values").classList.toggle("shown"); $("tables").classList.toggle("on", on); };
  const head = (...names) => el("thead", {}, el("tr", {}, ...names.map((n) => el("th", {scope: "col"}, n))));
  const line = (name, n) => {
    const cells = Array.from({length: n}, () => el("td"));
    return {tr: el("tr", {}, el("th", {scope: "row"}, name), ...cells), cells, text: cells.map(() => "")};
  };
  const sbmRows = S.sbms.map((s) => line(s.name, 5));
  $("sbm-table").replaceChildren(el("caption", {}, "V_SBM of every SBM (eq. 5: drives + perception + effect)"),
    head("SBM", "V_SBM", "drives", "perception", "effect", "selected"), el("tbody", {}, ...sbmRows.map((r) => r.tr)));
  S.tables = S.sbms.map((s, k) => ({s, sbm: sbmRows[k], dbms: s.dbms.map((n) => line(n, 6))}));
  $("dbm-tables").replaceChildren(...S.tables.map(({s, dbms}) => el("table", {class: "dbm-table", data: {sbm: s.name}},
    el("caption", {}, `DBMs of SBM ${s.name} (eqs. 1, 2)`), head("DBM", "V", "V̂", "STEP", "released", "next", "on selected path"),
    el("tbody", {}, ...dbms.map((r) => r.tr)))));
}

function fill(r, values) {  // a table row's cells, touched only where the text changed
  values.forEach((v, j) => { if (r.text[j] !== v) { r.text[j] = v; r.cells[j].textContent = v; } });
}

function drawTables() {
  const t = S.cur, sel = t.selected, st = S.info.header.sbms;
  const s = S.sbms.find((x) => x.name === sel.sbm);
  const path = s ? [...selectedPath(s)].map((i) => s.dbms[i]) : [];
  $("path-text").textContent = `tick ${t.tick}: SBM ${sel.sbm}, DBM ${sel.dbm ?? "(explore)"}` +
    (path.length ? ` (path to the goal: ${path.join(" → ")})` : "") +
    `, AP ${sel.ap ?? "(learner)"}, action ${Array.isArray(sel.action) ? "joints" : sel.action} [${sel.reason}]`;
  $("tree").setAttribute("aria-label", `behaviour tree; selected: SBM ${sel.sbm}, DBM ${sel.dbm ?? "(explore)"}; values in the tables`);
  for (const {s: x, sbm, dbms} of S.tables) {
    const v = t.sbms[x.name] || {}, cols = t.dbms[x.name], on = selectedPath(x);
    fill(sbm, [fmt(v.V), fmt(v.drives), fmt(v.perception), fmt(v.effect), x.name === sel.sbm ? "selected" : ""]);
    if (!cols) continue;
    dbms.forEach((r, i) => fill(r, [fmt(cols.V[i]), fmt(cols.V_hat[i]), String(cols.STEP[i]), String(cols.released[i]),
      st[x.name].next[i] ?? "(goal)", on.has(i) ? (x.dbms[i] === sel.dbm ? "selected" : "yes") : ""]));
  }
}

// ---------------------------------------------------------------- tree (canvas)
function setupTree() {
  const c = $("tree");
  let drag = null;
  c.addEventListener("wheel", (e) => {
    e.preventDefault();
    const f = Math.exp(-e.deltaY * 0.0015), v = S.view, r = c.getBoundingClientRect();
    const mx = e.clientX - r.left, my = e.clientY - r.top;
    const s = Math.min(3, Math.max(0.01, v.s * f));
    v.ox = mx - (mx - v.ox) * s / v.s; v.oy = my - (my - v.oy) * s / v.s; v.s = s;
    S.dirty = true;
  }, {passive: false});
  c.addEventListener("mousedown", (e) => { drag = {x: e.clientX, y: e.clientY, moved: false}; });
  window.addEventListener("mousemove", (e) => {
    if (!drag) return;
    const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
    if (Math.abs(dx) + Math.abs(dy) > 2) drag.moved = true;
    S.view.ox += dx; S.view.oy += dy; drag.x = e.clientX; drag.y = e.clientY; S.dirty = true;
  });
  window.addEventListener("mouseup", () => { setTimeout(() => { drag = null; }, 0); });
  c.addEventListener("click", (e) => { if (!drag || !drag.moved) inspect(hit(e)); });
  c.addEventListener("dblclick", (e) => toggleCollapse(hit(e)));
  $("fit").onclick = () => fit();
  $("follow").onclick = () => { S.follow = !S.follow; $("follow").classList.toggle("on", S.follow); };
  $("expand").onclick = async () => {
    for (const s of S.sbms) { s.collapsedSbm = false; if (s.collapsed.size) { s.collapsed.clear(); await relayout(s); } }
    layoutBands();
  };
  $("collapse").onclick = async () => { for (const s of S.sbms) if (s.dbms.length > AUTO_VISIBLE) await collapseDeep(s); };
  $("search").addEventListener("input", search);
  $("search").addEventListener("keydown", (e) => { if (e.key === "Enter") nextMatch(); });
  new ResizeObserver(() => { S.dirty = true; }).observe(c);
}

function hit(e) {
  const r = $("tree").getBoundingClientRect(), v = S.view;
  const wx = (e.clientX - r.left - v.ox) / v.s, wy = (e.clientY - r.top - v.oy) / v.s;
  for (const s of S.sbms) {
    if (wy >= s.y0 * ROWH && wy < (s.y0 + 1) * ROWH && wx < 20 + 400) return {sbm: s.name, header: true};
    if (s.collapsedSbm) continue;
    for (let i = 0; i < s.dbms.length; i++) {
      if (s.hidden[i]) continue;
      const x = nodeX(s, i), y = nodeY(s, i);
      if (wx >= x && wx <= x + BOXW && wy >= y && wy <= y + BOXH) return {sbm: s.name, node: i};
    }
  }
  return null;
}

function inspect(h) {
  if (!h || h.header) { S.focus = h ? {sbm: h.sbm} : null; $("details").replaceChildren(); if (S.cur) drawBars(); return; }
  const s = S.sbms.find((x) => x.name === h.sbm), st = S.info.header.sbms[h.sbm], i = h.node;
  const cols = dbmCols(h.sbm);
  S.focus = {sbm: h.sbm, node: i};
  const br = () => el("br");
  $("details").replaceChildren(el("b", {}, s.dbms[i]), ` (SBM ${h.sbm})`, br(), `pf: ${st.pf[i]}`,
    st.releaser[i] !== st.pf[i] ? `, releaser: ${st.releaser[i]}` : "", br(), `ap: ${st.ap[i]}`, br(),
    `next: ${st.next[i] ?? "(goal leaf)"} · ${s.parents[i].length} upstream`,
    ...(cols ? [br(), `V ${fmt(cols.V[i])} · V̂ ${fmt(cols.V_hat[i])} · STEP ${cols.STEP[i]} · released ${cols.released[i]}`] : []));
  if (S.cur) drawBars();
  S.dirty = true;
}

async function toggleCollapse(h) {
  if (!h) return;
  const s = S.sbms.find((x) => x.name === h.sbm);
  if (h.header) { s.collapsedSbm = !s.collapsedSbm; layoutBands(); return; }
  if (!s.parents[h.node].length) return;
  if (s.collapsed.has(h.node)) s.collapsed.delete(h.node); else s.collapsed.add(h.node);
  await relayout(s);
}

function search() {
  const q = $("search").value.trim().toLowerCase();
  S.matches = []; S.matchAt = -1;
  if (q) {
    for (const s of S.sbms) {
      const st = S.info.header.sbms[s.name];
      s.dbms.forEach((n, i) => {
        if (n.toLowerCase().includes(q) || st.pf[i].toLowerCase().includes(q) || st.ap[i].toLowerCase().includes(q)) S.matches.push([s, i]);
      });
    }
  }
  $("search-count").textContent = q ? `${S.matches.length} match${S.matches.length === 1 ? "" : "es"}` : "";
  S.dirty = true;
  if (S.matches.length) nextMatch();
}

async function nextMatch() {
  if (!S.matches.length) return;
  S.matchAt = (S.matchAt + 1) % S.matches.length;
  const [s, i] = S.matches[S.matchAt];
  await reveal(s, i);
  centreOn(s, i, Math.max(S.view.s, 0.6));
}

async function reveal(s, i) {  // expand whatever hides node i
  if (s.collapsedSbm) { s.collapsedSbm = false; layoutBands(); }
  if (s.hidden[i]) {
    for (let n = s.child[i]; n >= 0; n = s.child[n]) s.collapsed.delete(n);
    await relayout(s);
  }
}

function centreOn(s, i, scale) {
  const c = $("tree"), v = S.view;
  v.s = scale;
  v.ox = c.clientWidth / 2 - (nodeX(s, i) + BOXW / 2) * v.s;
  v.oy = c.clientHeight / 2 - (nodeY(s, i) + BOXH / 2) * v.s;
  S.dirty = true;
}

function keepInView() {
  const sel = S.cur.selected, s = S.sbms.find((x) => x.name === sel.sbm);
  if (!s || sel.dbm == null || s.collapsedSbm) return;
  let i = s.dbms.indexOf(sel.dbm);
  while (i >= 0 && s.hidden[i]) i = s.child[i];  // collapsed away: its visible step to the goal
  if (i < 0) return;
  const c = $("tree"), v = S.view;
  const x = nodeX(s, i) * v.s + v.ox, y = nodeY(s, i) * v.s + v.oy;
  if (x < 0 || y < 0 || x + BOXW * v.s > c.clientWidth || y + BOXH * v.s > c.clientHeight) centreOn(s, i, v.s);
}

function fit() {
  const c = $("tree"), w = c.clientWidth || 800, h = c.clientHeight || 500;
  const s = Math.max(0.01, Math.min(1.2, w / (S.width * COLW + 40), h / (S.height * ROWH + 20)));
  S.view = {s, ox: 20 * s, oy: 10};
  S.dirty = true;
}

function frame() {
  if (S.dirty) { S.dirty = false; drawTree(); drawScene(); drawTimeline(); }
  requestAnimationFrame(frame);
}

function drawTree() {
  const c = $("tree"), dpr = window.devicePixelRatio || 1;
  const W = c.clientWidth, H = c.clientHeight;
  if (c.width !== W * dpr || c.height !== H * dpr) { c.width = W * dpr; c.height = H * dpr; }
  const g = c.getContext("2d"), v = S.view;
  g.setTransform(dpr, 0, 0, dpr, 0, 0);
  g.clearRect(0, 0, W, H);
  g.setTransform(dpr * v.s, 0, 0, dpr * v.s, dpr * v.ox, dpr * v.oy);
  const x0 = -v.ox / v.s - COLW, x1 = (W - v.ox) / v.s + COLW, y0 = -v.oy / v.s - ROWH, y1 = (H - v.oy) / v.s + ROWH;
  const detail = v.s >= 0.45, sel = S.cur && S.cur.selected;
  const matched = new Set(S.matches.map(([s, i]) => `${s.name}\u0000${i}`));
  const drawn = [];
  for (const s of S.sbms) {
    const top = s.y0 * ROWH, bottom = (s.y0 + 1 + (s.collapsedSbm ? 0 : s.rows)) * ROWH;
    if (bottom < y0 || top > y1) continue;
    const sv = S.cur && S.cur.sbms[s.name];
    g.fillStyle = sel && sel.sbm === s.name ? ORANGE : "#212529";
    g.font = `bold ${Math.max(13, 6 / v.s)}px system-ui`;
    g.fillText(`${s.collapsedSbm ? "▸" : "▾"} SBM ${s.name}${sv ? `   V_SBM = ${fmt(sv.V)}` : ""}${s.collapsedSbm ? `  (${s.dbms.length} DBMs)` : ""}`, 20, top + ROWH * 0.65);
    if (s.collapsedSbm) continue;
    const cols = dbmCols(s.name), path = selectedPath(s);
    const maxV = cols ? Math.max(1e-9, ...cols.V) : 1;
    g.lineWidth = 1 / Math.max(v.s, 0.5);
    for (let i = 0; i < s.dbms.length; i++) {  // edges, towards the goal
      const ch = s.child[i];
      if (ch < 0 || s.hidden[i]) continue;
      const ax = nodeX(s, i) + BOXW, ay = nodeY(s, i) + BOXH / 2, bx = nodeX(s, ch), by = nodeY(s, ch) + BOXH / 2;
      if (Math.max(ax, bx) < x0 || Math.min(ax, bx) > x1 || Math.max(ay, by) < y0 || Math.min(ay, by) > y1) continue;
      const on = path.has(i);
      g.strokeStyle = on ? ORANGE : "#adb5bd"; g.lineWidth = on ? 3 : 1;
      g.beginPath(); g.moveTo(ax, ay); g.bezierCurveTo(ax + 14, ay, bx - 14, by, bx, by); g.stroke();
    }
    for (let i = 0; i < s.dbms.length; i++) {  // nodes
      if (s.hidden[i]) continue;
      const x = nodeX(s, i), y = nodeY(s, i);
      if (x > x1 || x + BOXW < x0 || y > y1 || y + BOXH < y0) continue;
      const lit = cols && cols.STEP[i] > 0, rel = cols && cols.V_hat[i] > 0;
      g.fillStyle = lit ? LIT : rel ? RELEASED : IDLE;
      g.fillRect(x, y, BOXW, BOXH);
      const chosen = sel && sel.sbm === s.name && s.dbms[i] === sel.dbm;
      const focus = S.focus && S.focus.sbm === s.name && S.focus.node === i;
      if (detail || path.has(i) || matched.size) {
        g.strokeStyle = matched.has(`${s.name}\u0000${i}`) ? "#ae3ec9" : path.has(i) ? ORANGE : focus ? "#1c7ed6" : "#868e96";
        g.lineWidth = chosen ? 4 : path.has(i) || focus || matched.has(`${s.name}\u0000${i}`) ? 2.5 : 1;
        g.strokeRect(x, y, BOXW, BOXH);
      }
      if (cols) {  // V as a bar along the bottom edge
        g.fillStyle = chosen ? ORANGE : "#4c6ef5";
        g.fillRect(x, y + BOXH - 4, BOXW * Math.max(0, cols.V[i]) / maxV, 4);
      }
      if (detail) {
        g.fillStyle = "#212529"; g.font = `${chosen ? "bold " : ""}12px system-ui`;
        g.fillText(clip(g, s.dbms[i], BOXW - 30), x + 6, y + 14);
        if (cols) { g.font = "10px system-ui"; g.fillStyle = "#495057"; g.fillText(`V ${fmt(cols.V[i])}  V̂ ${fmt(cols.V_hat[i])}`, x + 6, y + 26); }
        if (s.collapsed.has(i)) { g.fillStyle = "#1c7ed6"; g.font = "bold 11px system-ui"; g.fillText(`+${countUp(s, i)}`, x + BOXW - 28, y + 14); }
        drawn.push(s.dbms[i]);
      }
    }
  }
  S.drawn = drawn;
}

function clip(g, text, w) {
  if (g.measureText(text).width <= w) return text;
  let t = text;
  while (t.length > 1 && g.measureText(t + "…").width > w) t = t.slice(0, -1);
  return t + "…";
}

function countUp(s, i) {
  let n = 0; const stack = [...s.parents[i]];
  while (stack.length) { n++; stack.push(...s.parents[stack.pop()]); }
  return n;
}

// ---------------------------------------------------------------- scene (arena or arm)
function drawScene() {
  const c = $("scene"), g = c.getContext("2d"), sc = S.info.header.scene, W = c.width, H = c.height;
  c.hidden = !sc;  // a world without a scene (e.g. a percept stream): no picture
  if (!sc) return;
  g.setTransform(1, 0, 0, 1, 0, 0); g.clearRect(0, 0, W, H);
  if (sc.kind === "arm") { drawArm(g, sc, W, H); return; }
  const h = sc.half_size, k = (W - 20) / (2 * h);
  const X = (x) => 10 + (x + h) * k, Y = (y) => H - 10 - (y + h) * k;
  g.strokeStyle = "#343a40"; g.lineWidth = 4; g.strokeRect(X(-h), Y(h), 2 * h * k, 2 * h * k);
  for (const o of sc.zones || []) {  // the scene names its zones: nothing here knows a world
    g.fillStyle = o.colour + "88"; g.beginPath(); g.arc(X(o.x), Y(o.y), o.r * k, 0, 2 * Math.PI); g.fill();
    g.fillStyle = "#495057"; g.font = "11px system-ui"; g.fillText(o.name, X(o.x) - 10, Y(o.y) + 4);
  }
  const upto = S.cur ? S.cur.tick + 1 : S.path.length, pts = S.path.slice(0, upto);
  if (pts.length) {
    g.strokeStyle = "#4c6ef5"; g.lineWidth = 2; g.beginPath(); g.moveTo(X(pts[0][0]), Y(pts[0][1]));
    for (const p of pts) g.lineTo(X(p[0]), Y(p[1]));
    g.stroke();
  }
  if (!S.cur) return;
  const tr = S.cur.true, pc = S.cur.percepts, [px, py, ph] = sc.pose || [], src = px in tr ? tr : pc;
  for (const o of sc.bodies || []) {  // a body's centre is the true state's NAME.x, NAME.y
    const x = tr[o.name + ".x"], y = tr[o.name + ".y"], b = o.half * k;
    if (x !== undefined && y !== undefined) { g.fillStyle = o.colour; g.fillRect(X(x) - b, Y(y) - b, 2 * b, 2 * b); }
  }
  if (!sc.pose || !(px in src)) return;  // the scene names no robot pose
  const rx = X(src[px]), ry = Y(src[py]), hd = src[ph] * Math.PI / 180;
  const fov = sc.half_fov * Math.PI / 180, reach = Math.min(sc.camera_range, 0.8) * k;
  g.save(); g.beginPath(); g.rect(X(-h), Y(h), 2 * h * k, 2 * h * k); g.clip();
  g.fillStyle = "#fab00533"; g.beginPath(); g.moveTo(rx, ry); g.arc(rx, ry, reach, -hd - fov, -hd + fov); g.closePath(); g.fill();
  g.restore();
  g.fillStyle = "#495057"; g.beginPath(); g.arc(rx, ry, sc.robot_radius * k, 0, 2 * Math.PI); g.fill();
  g.strokeStyle = "#fff"; g.lineWidth = 2; g.beginPath(); g.moveTo(rx, ry);
  g.lineTo(rx + sc.robot_radius * k * Math.cos(-hd), ry + sc.robot_radius * k * Math.sin(-hd)); g.stroke();
}

function armPoints(sc, q) {  // planar chain: each joint angle is relative to the previous link
  const pts = [[0, 0]]; let a = 0;
  sc.links.forEach((len, j) => {
    a += (q[j] ?? 0) * sc.joint_range_deg * Math.PI / 180;
    const [x, y] = pts[pts.length - 1]; pts.push([x + len * Math.cos(a), y + len * Math.sin(a)]);
  });
  return pts;
}

function drawArm(g, sc, W, H) {
  const reach = sc.links.reduce((a, b) => a + b, 0), k = (W / 2 - 15) / reach;
  const X = (x) => W / 2 + x * k, Y = (y) => H / 2 - y * k;
  for (const [name, q] of Object.entries(sc.goals)) {
    const p = armPoints(sc, q).pop(); g.fillStyle = "#74c0fc"; g.beginPath(); g.arc(X(p[0]), Y(p[1]), 9, 0, 2 * Math.PI); g.fill();
    g.fillStyle = "#1864ab"; g.fillText(name, X(p[0]) - 3, Y(p[1]) + 4);
  }
  if (!S.cur) return;
  const q = sc.links.map((_, j) => S.cur.true[`q${j}`] ?? S.cur.percepts[`arm.q${j}`]);
  const pts = armPoints(sc, q);
  g.strokeStyle = "#495057"; g.lineWidth = 6; g.beginPath(); g.moveTo(X(0), Y(0));
  for (const p of pts) g.lineTo(X(p[0]), Y(p[1]));
  g.stroke();
  g.fillStyle = ORANGE; for (const p of pts) { g.beginPath(); g.arc(X(p[0]), Y(p[1]), 5, 0, 2 * Math.PI); g.fill(); }
}

// ---------------------------------------------------------------- timeline of switches
function totalTicks() {
  if (S.info.mode === "replay") return Math.max(1, S.info.ticks);
  return Math.max(1, S.info.header.max_steps, S.cur ? S.cur.tick + 1 : 0);
}
function colour(name, i) { let h = 0; for (const ch of String(name)) h = (h * 31 + ch.charCodeAt(0)) % 360; return `hsl(${(h + i * 47) % 360} 60% 62%)`; }

function setupTimeline() {
  $("timeline").addEventListener("click", (e) => {
    if (S.info.mode !== "replay") return;
    const r = e.target.getBoundingClientRect();
    seek(Math.round((e.clientX - r.left) / r.width * (totalTicks() - 1)));
  });
}

function drawTimeline() {
  const c = $("timeline"), W = c.clientWidth, H = 46, g = c.getContext("2d");
  if (c.width !== W) c.width = W;
  g.clearRect(0, 0, W, H);
  const n = totalTicks(), end = S.info.mode === "replay" ? n : (S.cur ? S.cur.tick + 1 : 0);
  const sw = S.switches, k = W / n;
  const names = Object.keys(S.info.header.sbms);
  for (let i = 0; i < sw.length; i++) {
    const a = sw[i].tick, b = i + 1 < sw.length ? sw[i + 1].tick : end;
    g.fillStyle = colour(sw[i].sbm, names.indexOf(sw[i].sbm)); g.fillRect(a * k, 4, Math.max(1, (b - a) * k), 14);
    g.fillStyle = colour(sw[i].dbm ?? sw[i].ap ?? "-", 3); g.fillRect(a * k, 20, Math.max(1, (b - a) * k), 14);
    g.fillStyle = "#212529"; g.fillRect(a * k, 2, 1, 34);
    if ((b - a) * k > 60) { g.font = "10px system-ui"; g.fillText(`${sw[i].sbm}`, a * k + 3, 15); g.fillText(`${sw[i].dbm ?? sw[i].ap ?? "explore"}`, a * k + 3, 31); }
  }
  if (S.cur) { g.fillStyle = ORANGE; g.fillRect(S.cur.tick * k - 1, 0, 3, 40); }
  g.fillStyle = "#868e96"; g.font = "10px system-ui"; g.fillText(`switches: ${sw.length}   ticks: ${end}`, 4, 44);
}

// ---------------------------------------------------------------- live
function setupLive() {
  $("live-controls").hidden = false;
  const speed = $("speed");
  const st = S.status || {speed: 0, paused: false};
  speed.value = String(Math.max(0, SPEEDS.indexOf(st.speed)));
  if (SPEEDS.indexOf(st.speed) < 0) speed.value = String(SPEEDS.findIndex((x) => x >= st.speed || x === 0));
  const post = (body) => send("/api/control", body).then((r) => r.json()).then((st) => { if (!st.error) liveStatus(st); });
  $("pause").onclick = () => post({action: S.status && S.status.paused ? "resume" : "pause"});
  $("step").onclick = () => post({action: "step"});
  speed.oninput = () => post({action: "speed", speed: SPEEDS[+speed.value]});
  liveStatus(st);
  S.switches = []; S.path = [];  // the event stream sends them all from the start
  const es = new EventSource("/api/events");
  es.onmessage = (e) => {
    const m = JSON.parse(e.data);
    S.switches.push(...m.switches); S.path.push(...m.path);
    liveStatus(m.status);
    if (m.tick) showTick(m.tick);
    if (m.status.finished) es.close();
    S.dirty = true;
  };
  es.onerror = () => {  // a refused stream (503: too many pages) is not retried
    if (es.readyState === EventSource.CLOSED) $("verdict").textContent = "no live updates: the monitor refused the stream";
  };
}

function liveStatus(st) {
  S.status = st;
  $("pause").textContent = st.paused ? "Resume" : "Pause";
  $("speed-label").textContent = st.speed ? `${st.speed} ticks/s` : "max";
  $("of").textContent = ` / ${S.info.header.max_steps}`;
  const r = st.result;
  $("verdict").textContent = r ? `${r.success ? "success" : "failure"}: ${r.message}` : st.paused ? "paused" : "running";
  document.body.dataset.paused = st.paused ? "1" : "0";
}

// ---------------------------------------------------------------- replay
function setupReplay() {
  $("replay-controls").hidden = false;
  const sc = $("scrubber");
  sc.max = String(S.info.ticks - 1);
  $("of").textContent = ` / ${S.info.ticks - 1}`;
  const r = S.info.result;
  $("verdict").textContent = r ? `${r.success ? "success" : "failure"}: ${r.message}` : "unfinished trace";
  sc.oninput = () => seek(+sc.value);
  $("prev").onclick = () => seek(S.replayTick - 1);
  $("next").onclick = () => seek(S.replayTick + 1);
  $("play").onclick = () => {
    if (S.playing) { clearInterval(S.playing); S.playing = null; $("play").textContent = "Play"; return; }
    $("play").textContent = "Stop";
    S.playing = setInterval(() => { if (S.replayTick >= S.info.ticks - 1) $("play").click(); else seek(S.replayTick + 1); }, 50);
  };
  document.querySelectorAll("[data-jump]").forEach((b) => { b.onclick = () => jump(b.dataset.jump, +1); });
  document.querySelectorAll("[data-back]").forEach((b) => { b.onclick = () => jump(b.dataset.back, -1); });
  window.addEventListener("keydown", (e) => {
    if (e.target.tagName === "INPUT" && e.target.type === "search") return;
    if (e.key === "ArrowRight") seek(S.replayTick + 1); else if (e.key === "ArrowLeft") seek(S.replayTick - 1);
  });
  if (S.info.ticks) seek(0);
}

function changes(kind) {  // ticks where the selected SBM, DBM or AP changed
  const out = []; let last;
  for (const s of S.switches) { if (!out.length || s[kind] !== last) out.push(s.tick); last = s[kind]; }
  return out;
}

function jump(kind, dir) {
  const ticks = changes(kind), t = S.replayTick;
  const to = dir > 0 ? ticks.find((x) => x > t) : [...ticks].reverse().find((x) => x < t);
  if (to !== undefined) seek(to);
}

async function seek(n) {
  n = Math.max(0, Math.min(S.info.ticks - 1, n | 0));
  S.replayTick = n;
  $("scrubber").value = String(n);
  let line = S.cache.get(n);
  if (!line) {
    const r = await fetch(`/api/tick/${n}`);
    line = await r.json();
    if (S.cache.size > 500) S.cache.clear();
    S.cache.set(n, line);
  }
  if (S.replayTick === n) showTick(line);
}

start();
