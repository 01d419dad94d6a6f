// The teaching page's script: draws TeachSession.view() (server-sent "state" events) and sends the
// person's picks to teach_node's API (gail_footstep/teach/web.py). Units: metres, odom frame.
"use strict";
(function () {
  const COLOURS = ["#e63333", "#33b333", "#3366e6", "#e6b31a"]; // LF RF LH RH (conversions.LEG_COLOURS_RGB)
  const STATUS_COLOURS = { ok: "#1a9a1a", refused: "#d01010", unverified: "#888", keep: "#444" };
  const token = new URLSearchParams(location.search).get("token");
  const side = document.getElementById("side"), top = document.getElementById("top");
  const sctx = side.getContext("2d"), tctx = top.getContext("2d");
  const teach = { state: null, map: null, leg: 2, lastReply: null, sidePx: null, topPx: null };
  window.teach = teach;

  function api(path, body) {
    const url = path + (token ? "?token=" + encodeURIComponent(token) : "");
    return fetch(url, { method: "POST", headers: { "Content-Type": "application/json" },
                        body: JSON.stringify(body || {}) }).then(r => r.json());
  }
  function say(text, kind) {
    const m = document.getElementById("message");
    m.textContent = text; m.className = kind || "";
  }

  // ---------------------------------------------------------------- side view: x -> px, z -> px
  function sideFrame(s) {
    const p = s.profiles.left;
    const x0 = p.x0, x1 = p.x0 + p.dx * (p.z.length - 1);
    let zs = [];
    for (const side of ["left", "right"]) for (const z of s.profiles[side].z) if (z !== null) zs.push(z);
    for (const f of s.feet) zs.push(f[2]);
    const zmin = Math.min(...zs) - 0.15, zmax = Math.max(...zs) + 0.35;
    const w = side.width, h = side.height, pad = 30;
    // one scale for x and z (a true side profile) unless the range is too tall
    const k = Math.min((w - 2 * pad) / (x1 - x0), (h - 2 * pad) / (zmax - zmin));
    return { x0, x1, zmin, zmax, k, pad, h,
             px: x => pad + (x - x0) * k, pz: z => h - pad - (z - zmin) * k, x: px => x0 + (px - pad) / k };
  }
  function drawSide(s) {
    sctx.clearRect(0, 0, side.width, side.height);
    if (!s.profiles || !s.feet) { sctx.fillText("waiting for the map and the feet...", 20, 20); return; }
    const F = sideFrame(s);
    teach.sidePx = x => { const r = side.getBoundingClientRect(); return [r.left + F.px(x), r.top + F.pz(0) ]; };
    teach.sideX = F.x;
    sctx.strokeStyle = "#eee"; sctx.lineWidth = 1;
    for (let x = Math.ceil(F.x0 * 10) / 10; x <= F.x1; x += 0.1) {
      sctx.beginPath(); sctx.moveTo(F.px(x), 0); sctx.lineTo(F.px(x), F.h); sctx.stroke();
    }
    if (s.staircase) {
      sctx.fillStyle = "rgba(30,160,30,0.25)";
      for (const [a, b] of s.staircase.safe) sctx.fillRect(F.px(a), F.h - 12, Math.max(1, (b - a) * F.k), 8);
      sctx.strokeStyle = "#999"; sctx.lineWidth = 3;
      for (const [a, b, z] of s.staircase.treads) {
        sctx.beginPath(); sctx.moveTo(F.px(a), F.pz(z)); sctx.lineTo(F.px(b), F.pz(z)); sctx.stroke();
      }
    }
    for (const [name, dash] of [["left", []], ["right", [5, 4]]]) {
      const p = s.profiles[name];
      sctx.setLineDash(dash); sctx.strokeStyle = "#222"; sctx.lineWidth = 1.5; sctx.beginPath();
      let pen = false;
      p.z.forEach((z, i) => {
        if (z === null) { pen = false; return; }
        const X = F.px(p.x0 + i * p.dx), Z = F.pz(z);
        if (pen) sctx.lineTo(X, Z); else sctx.moveTo(X, Z);
        pen = true;
      });
      sctx.stroke();
    }
    sctx.setLineDash([]);
    const strip = s.strips ? s.strips[String(teach.leg)] : null;
    if (strip && s.feet) {
      const zf = s.feet[teach.leg][2];
      for (const c of strip) {
        sctx.fillStyle = STATUS_COLOURS[c.status]; sctx.beginPath();
        sctx.arc(F.px(c.x), F.pz(zf) + 18, 4, 0, 2 * Math.PI); sctx.fill();
      }
    }
    s.feet.forEach((f, leg) => {
      sctx.fillStyle = COLOURS[leg]; sctx.beginPath(); sctx.arc(F.px(f[0]), F.pz(f[2]), leg === teach.leg ? 8 : 6, 0, 2 * Math.PI);
      sctx.fill(); sctx.fillStyle = "#000";
      sctx.fillText(s.legs[leg], F.px(f[0]) + (leg % 2 ? 4 : -18), F.pz(f[2]) - 12);
    });
    for (const td of s.touchdowns.slice(-4)) {
      sctx.strokeStyle = COLOURS[s.legs.indexOf(td.leg)]; sctx.lineWidth = 2;
      sctx.strokeRect(F.px(td.x) - 4, F.pz(td.z) - 4, 8, 8);
    }
    for (const [leg, c] of Object.entries(s.picks)) {
      const x = F.px(c.x), z = F.pz(s.feet[leg][2]);
      sctx.strokeStyle = STATUS_COLOURS[c.status]; sctx.lineWidth = 3; sctx.beginPath();
      sctx.moveTo(x - 7, z - 7); sctx.lineTo(x + 7, z + 7); sctx.moveTo(x + 7, z - 7); sctx.lineTo(x - 7, z + 7); sctx.stroke();
    }
  }

  // ---------------------------------------------------------------- top view: the map grid
  // The top view shows the map around the feet: TOP_BEHIND_M behind the rearmost foot to
  // TOP_AHEAD_M ahead of the foremost, TOP_HALF_WIDTH_M either side of the base.
  const TOP_BEHIND_M = 0.6, TOP_AHEAD_M = 1.8, TOP_HALF_WIDTH_M = 0.75;
  function drawTop(s) {
    tctx.fillStyle = "#e4e4e4"; tctx.fillRect(0, 0, top.width, top.height); // outside the map
    const m = teach.map;
    if (!m || !s.feet) { tctx.fillStyle = "#000"; tctx.fillText("waiting for the map...", 20, 20); return; }
    const n = m.n, res = m.resolution;
    const xmin = m.centre[0] - 0.5 * n * res, ymin = m.centre[1] - 0.5 * n * res;
    const fx = s.feet.map(f => f[0]), yc = s.base ? s.base.y : 0.0;
    const wx0 = Math.min(...fx) - TOP_BEHIND_M, wx1 = Math.max(...fx) + TOP_AHEAD_M;
    // at least TOP_HALF_WIDTH_M either side, more where the canvas is taller than the window
    const half = Math.max(TOP_HALF_WIDTH_M, 0.5 * (wx1 - wx0) * top.height / top.width);
    const wy0 = yc - half, wy1 = yc + half;
    const k = Math.min(top.width / (wx1 - wx0), top.height / (wy1 - wy0));
    const X = x => (x - wx0) * k, Y = y => top.height - (y - wy0) * k;
    let lo = Infinity, hi = -Infinity;
    for (const v of m.mm) if (v !== m.unknown) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
    const span = Math.max(hi - lo, 1), cell = Math.ceil(res * k);
    for (let r = 0; r < n; r++) {
      const x = xmin + r * res;
      if (x + res < wx0 || x > wx1) continue;
      for (let c = 0; c < n; c++) {
        const y = ymin + c * res;
        if (y + res < wy0 || y > wy1) continue;
        const v = m.mm[r * n + c];
        if (v === m.unknown) tctx.fillStyle = ((r + c) % 4) < 2 ? "#dc3cc8" : "#f7e1f3";
        else { const g = Math.round(40 + 200 * (v - lo) / span); tctx.fillStyle = `rgb(${g},${g},${Math.round(0.8 * g + 40)})`; }
        tctx.fillRect(Math.floor(X(x)), Math.floor(Y(y + res)), cell, cell);
      }
    }
    teach.topPx = (x, y) => { const b = top.getBoundingClientRect(); return [b.left + X(x), b.top + Y(y)]; };
    teach.topX = px => wx0 + px / k;
    s.feet.forEach((f, leg) => {
      tctx.fillStyle = COLOURS[leg]; tctx.strokeStyle = "#000"; tctx.lineWidth = 1; tctx.beginPath();
      tctx.arc(X(f[0]), Y(f[1]), leg === teach.leg ? 7 : 5, 0, 2 * Math.PI); tctx.fill(); tctx.stroke();
    });
    for (const td of s.touchdowns.slice(-4)) {
      tctx.strokeStyle = COLOURS[s.legs.indexOf(td.leg)]; tctx.lineWidth = 2; tctx.strokeRect(X(td.x) - 4, Y(td.y) - 4, 8, 8);
    }
    for (const [leg, c] of Object.entries(s.picks)) {
      const x = X(c.x), y = Y(s.feet[leg][1]);
      tctx.strokeStyle = STATUS_COLOURS[c.status]; tctx.lineWidth = 3; tctx.beginPath();
      tctx.moveTo(x - 6, y - 6); tctx.lineTo(x + 6, y + 6); tctx.moveTo(x + 6, y - 6); tctx.lineTo(x - 6, y + 6); tctx.stroke();
    }
  }

  // ---------------------------------------------------------------- state, controls
  function render() {
    const s = teach.state;
    if (!s) return;
    const check = s.check ? `${s.check.status}${s.check.reason ? " (" + s.check.reason + ")" : ""}` : "-";
    document.getElementById("status").textContent =
      `t = ${s.t.toFixed(2)} s | controller: ${!s.ready ? "start-up survey" : s.busy ? "stepping" : s.idle ? "waiting for your set" : "set on its way"}` +
      ` | sets sent ${s.sets_sent}, completed ${s.completed_sets}` +
      (s.undone_sets.length ? ` (taken back: ${s.undone_sets.join(", ")})` : "") + ` | this set: ${check}`;
    document.getElementById("picks").innerHTML = s.legs.map((name, leg) => {
      const c = s.picks[String(leg)];
      const text = c ? `${c.x.toFixed(3)} m ${c.status}` : "keep";
      return `<span style="color:${c ? STATUS_COLOURS[c.status] : "#444"}">${name}: ${text}</span>`;
    }).join("");
    for (let leg = 0; leg < 4; leg++) {
      const b = document.getElementById("leg-" + leg);
      b.classList.toggle("selected", leg === teach.leg); b.style.background = COLOURS[leg] + "55";
    }
    document.getElementById("step").disabled = !s.idle;
    drawSide(s); drawTop(s);
  }
  function pick(x) {
    return api("/api/pick", { leg: teach.leg, x: x }).then(c => {
      teach.lastReply = c;
      if (c.error) say(c.error, "refused");
      else say(`${teach.state.legs[teach.leg]} at x = ${c.x.toFixed(3)} m: ${c.status}${c.reason ? ": " + c.reason : ""}`,
               c.status === "refused" ? "refused" : "ok");
      return c;
    });
  }
  teach.pick = pick;
  side.addEventListener("click", ev => { if (teach.sideX) pick(teach.sideX(ev.offsetX)); });
  top.addEventListener("click", ev => { if (teach.topX) pick(teach.topX(ev.offsetX * top.width / top.clientWidth)); });
  side.addEventListener("mousemove", ev => {
    const s = teach.state;
    if (!s || !s.strips || !teach.sideX) return;
    const x = teach.sideX(ev.offsetX), strip = s.strips[String(teach.leg)] || [];
    let best = null;
    for (const c of strip) if (!best || Math.abs(c.x - x) < Math.abs(best.x - x)) best = c;
    side.title = best ? `${s.legs[teach.leg]} x = ${best.x.toFixed(3)} m: ${best.status}${best.reason ? ": " + best.reason : ""}` : "";
  });
  for (let leg = 0; leg < 4; leg++)
    document.getElementById("leg-" + leg).addEventListener("click", () => { teach.leg = leg; render(); });
  document.addEventListener("keydown", ev => { if ("1234".includes(ev.key)) { teach.leg = Number(ev.key) - 1; render(); } });
  document.getElementById("keep").addEventListener("click", () => api("/api/keep", { leg: teach.leg }).then(() => say(`${teach.state.legs[teach.leg]} keeps its foot`, "ok")));
  document.getElementById("undo").addEventListener("click", () => api("/api/undo").then(r => say(r.leg === null ? "nothing to undo" : `${teach.state.legs[r.leg]}'s pick taken back`, "ok")));
  document.getElementById("undo-set").addEventListener("click", () => api("/api/undo_set").then(r => {
    teach.lastReply = r; say(r.set === null ? "not taken back: " + r.reason : `set ${r.set} taken back: no demonstration`,
                             r.set === null ? "refused" : "ok");
  }));
  document.getElementById("step").addEventListener("click", () => api("/api/step").then(r => {
    teach.lastReply = r; say(r.sent ? "set sent" : "not sent: " + r.reason, r.sent ? "ok" : "refused");
  }));
  document.getElementById("reset").addEventListener("click", () => api("/api/reset").then(() => say("episode abandoned; the world restarts", "ok")));
  document.getElementById("end").addEventListener("click", () => api("/api/end").then(() => say("episode ended; its bag is kept", "ok")));

  const events = new EventSource("/events" + (token ? "?token=" + encodeURIComponent(token) : ""));
  events.addEventListener("state", ev => {
    const s = JSON.parse(ev.data);
    if (s.map) {
      const bytes = Uint8Array.from(atob(s.map.mm_b64), ch => ch.charCodeAt(0));
      teach.map = { ...s.map, mm: new Int16Array(bytes.buffer) };
    }
    teach.state = s; render();
  });
  events.onerror = () => { document.getElementById("status").textContent = "disconnected: reconnecting..."; };
})();
