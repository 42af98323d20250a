// The coneqsa console page: the picture from /api/events (server-sent events), the form to /api/ask.
// Every text shown comes from the server as data and is set with textContent, never parsed as HTML.
"use strict";

(() => {
  const $ = (id) => document.getElementById(id);
  const SVG = "http://www.w3.org/2000/svg";
  const status = { lastSeq: 0, gaps: 0, received: 0, epoch: "" };
  window.coneqsaConsole = status; // read by the browser test

  let token = "";
  let priv = false;
  let picture = null; // {house, t, step, robot, path, questions: Map, notice, server_unix}
  let planSeed = null;
  let clockOffset = 0; // browser unix seconds minus the server's
  const mine = new Set(JSON.parse(sessionStorage.getItem("coneqsa-mine") || "[]"));

  function takeToken() {
    const m = /(?:^|[#&])token=([^&]+)/.exec(location.hash);
    if (m) {
      token = decodeURIComponent(m[1]);
      sessionStorage.setItem("coneqsa-token", token);
      history.replaceState(null, "", location.pathname + location.search);
    } else {
      token = sessionStorage.getItem("coneqsa-token") || "";
    }
    $("token").value = token;
  }

  function withToken(url) {
    return priv && token ? `${url}?token=${encodeURIComponent(token)}` : url;
  }

  // ------------------------------------------------------------------------------------------ the plan
  async function loadPlan(seed) {
    planSeed = seed;
    if (seed === null || seed === undefined) return;
    const r = await fetch(withToken("/api/plan.svg"), { headers: token ? { "X-Coneqsa-Token": token } : {} });
    if (!r.ok) return;
    const [x0, y0, x1, y1] = (r.headers.get("x-plan-view") || "0,0,10,10").split(",").map(Number);
    const blob = await r.blob();
    const img = $("plan-image");
    img.setAttribute("href", URL.createObjectURL(blob));
    img.setAttribute("x", x0);
    img.setAttribute("y", -y1);
    img.setAttribute("width", x1 - x0);
    img.setAttribute("height", y1 - y0);
    $("plan").setAttribute("viewBox", `${x0} ${-y1} ${x1 - x0} ${y1 - y0}`);
  }

  function drawRobot() {
    const r = picture.robot;
    $("robot").setAttribute("transform", `translate(${r.x} ${r.y}) rotate(${(r.yaw * 180) / Math.PI})`);
    drawPath();
    const g = $("frontiers");
    g.replaceChildren();
    for (const f of r.frontiers || []) {
      const c = document.createElementNS(SVG, "circle");
      c.setAttribute("class", "frontier");
      c.setAttribute("r", "0.16");
      c.setAttribute("cx", f[0]);
      c.setAttribute("cy", f[1]);
      g.appendChild(c);
    }
    const t = r.target;
    const show = Array.isArray(t);
    for (const id of ["target", "target-line"]) $(id).setAttribute("visibility", show ? "visible" : "hidden");
    if (show) {
      $("target").setAttribute("cx", t[0]);
      $("target").setAttribute("cy", t[1]);
      const l = $("target-line");
      l.setAttribute("x1", r.x); l.setAttribute("y1", r.y); l.setAttribute("x2", t[0]); l.setAttribute("y2", t[1]);
    }
  }

  // The path in runs of steps taken for one question, each run in that question's colour.
  function drawPath() {
    const g = $("path");
    g.replaceChildren();
    const pts = picture.path;
    let run = [];
    const flush = (qid) => {
      if (run.length < 2) return;
      const line = document.createElementNS(SVG, "polyline");
      line.setAttribute("class", "path");
      line.setAttribute("points", run.map((p) => `${p[0]},${p[1]}`).join(" "));
      const q = picture.questions.get(qid);
      if (q) line.style.stroke = q.color;
      g.appendChild(line);
    };
    for (let i = 1; i < pts.length; i++) {
      const qid = pts[i][2];
      if (run.length && qid !== run.qid) { flush(run.qid); run = [pts[i - 1]]; }
      if (!run.length) run = [pts[i - 1]];
      run.qid = qid;
      run.push(pts[i]);
    }
    flush(run.qid);
  }

  // ------------------------------------------------------------------------------------- the questions
  function el(tag, cls, text) {
    const e = document.createElement(tag);
    if (cls) e.className = cls;
    if (text !== undefined && text !== null) e.textContent = text;
    return e;
  }

  const num = (x, d = 2) => (x === null || x === undefined ? "–" : Number(x).toFixed(d));

  function card(q) {
    const li = el("li", "card");
    li.dataset.qid = q.qid;
    li.dataset.status = q.status;
    if (mine.has(q.qid)) li.classList.add("mine");
    if (mine.has(q.qid) && q.answer) li.classList.add("answered");
    const head = el("div", "head");
    const dot = el("span", "dot");
    dot.style.backgroundColor = q.color;
    head.append(dot, el("span", "qid", q.qid), el("span", "who", q.user ? `asked by ${q.user}` : "asked"),
                el("span", "status", q.status));
    li.append(head, el("div", "text", q.text || "(text not shown: refused before the agent read it)"));
    if (q.choices && q.choices.length) {
      li.append(el("div", "nums", "choices: " + q.choices.map((c, i) => `${"ABCD"[i]}: ${c}`).join(" · ")));
    }
    const nums = [`urgency ${num(q.urgency)} (the agent's estimate)`, `priority ${num(q.priority, 3)}`];
    if (q.steps) nums.push(`${q.steps} step${q.steps === 1 ? "" : "s"} explored for it`);
    if (q.asked_t !== null) nums.push(`asked at ${num(q.asked_t, 0)} s`);
    if (q.preempted_by && q.status === "preempted") nums.push(`set aside for ${q.preempted_by}`);
    if (q.waits_for && q.waits_for.length) nums.push(`waits for ${q.waits_for.join(", ")}`);
    li.append(el("div", "nums", nums.join(" · ")));
    if (q.refused) li.append(el("div", "answer", `refused: ${q.refused}`));
    if (q.answer) {
      const how = q.status === "answered directly" ? "from memory" : `after exploring ${q.steps} step${q.steps === 1 ? "" : "s"}`;
      li.append(el("div", "answer", `${q.answer}: ${q.answer_text || "?"} — confidence ${num(q.confidence)}, ${how}` +
                   (q.budget_spent ? " (the step budget ran out first)" : "") + ` at ${num(q.answered_t, 0)} s`));
      if (q.evidence && q.evidence.length) {
        const ul = el("ul", "evidence");
        for (const line of q.evidence) ul.append(el("li", null, line));
        li.append(ul);
      }
    }
    if (q.notes && q.notes.length) {
      const ul = el("ul", "notes");
      for (const line of q.notes) ul.append(el("li", null, `note: ${line}`));
      li.append(ul);
    }
    return li;
  }

  function drawQuestions() {
    const list = $("questions");
    const cards = [...picture.questions.values()].reverse().map(card);
    list.replaceChildren(...cards);
  }

  function drawHeader() {
    const h = picture.house;
    $("house").textContent = h.seed === null ? h.source || "waiting for an agent"
      : `house ${h.seed} (${h.scenario}) · ${h.method} · ${h.source}`;
    $("step").textContent = String(picture.step);
    $("speed").textContent = h.speed ? `(×${h.speed} wall time)` : "";
    const n = $("notice");
    n.hidden = !picture.notice;
    n.textContent = picture.notice || "";
  }

  function tickClock() {
    if (!picture || !picture.house.started_unix) return;
    const now = Date.now() / 1000 - clockOffset;
    const t = Math.max(picture.t, (now - picture.house.started_unix) * picture.house.speed);
    $("clock").textContent = `${Math.floor(t)} s`;
  }

  // ------------------------------------------------------------------------------------------ updates
  function takePicture(data) {
    const questions = new Map();
    for (const q of data.questions) questions.set(q.qid, q);
    picture = { ...data, questions };
    clockOffset = Date.now() / 1000 - data.server_unix;
    if (data.house.seed !== planSeed) loadPlan(data.house.seed);
    drawHeader(); drawRobot(); drawQuestions(); tickClock();
  }

  function applyChange(d) {
    if ("notice" in d) picture.notice = d.notice;
    if (d.t !== undefined) picture.t = d.t;
    if (d.step !== undefined) picture.step = d.step;
    if (d.robot) picture.robot = d.robot;
    if (d.path_add) picture.path.push(d.path_add);
    for (const q of d.questions || []) {
      const before = picture.questions.get(q.qid);
      picture.questions.set(q.qid, q);
      if (mine.has(q.qid) && q.answer && !(before && before.answer)) {
        say("ok", `Your question ${q.qid} was answered: ${q.answer}: ${q.answer_text || "?"}`);
      }
    }
    drawHeader();
    if (d.robot) drawRobot();
    if ((d.questions || []).length) drawQuestions();
  }

  function seqOf(e) {
    const i = e.lastEventId.lastIndexOf("-");
    status.epoch = e.lastEventId.slice(0, i);
    return Number(e.lastEventId.slice(i + 1));
  }

  function connect() {
    const es = new EventSource(withToken("/api/events"));
    const link = $("link");
    es.onopen = () => { link.textContent = "live"; link.classList.add("live"); };
    es.onerror = () => { link.textContent = "reconnecting…"; link.classList.remove("live"); };
    for (const kind of ["snapshot", "reset"]) {
      es.addEventListener(kind, (e) => {
        status.lastSeq = seqOf(e);
        status.received += 1;
        takePicture(JSON.parse(e.data));
      });
    }
    es.addEventListener("update", (e) => {
      const seq = seqOf(e);
      if (seq !== status.lastSeq + 1) status.gaps += 1;
      status.lastSeq = seq;
      status.received += 1;
      if (picture) applyChange(JSON.parse(e.data));
    });
  }

  // -------------------------------------------------------------------------------------------- asking
  function say(kind, text) {
    const m = $("form-message");
    m.className = kind;
    m.textContent = text;
  }

  async function ask(ev) {
    ev.preventDefault();
    token = $("token").value.trim();
    sessionStorage.setItem("coneqsa-token", token);
    const user = $("user").value.trim();
    const body = JSON.stringify({ text: $("text").value, choices: $("choices").value.split(",").map((c) => c.trim()),
                                  user: user === "" ? null : user });
    let r;
    try {
      r = await fetch("/api/ask", { method: "POST", body,
                                   headers: { "Content-Type": "application/json", "X-Coneqsa-Token": token } });
    } catch (err) {
      say("error", "The console cannot be reached; try again.");
      return;
    }
    let got = {};
    try { got = await r.json(); } catch (err) { got = {}; }
    if (r.status === 202) {
      mine.add(got.qid);
      sessionStorage.setItem("coneqsa-mine", JSON.stringify([...mine]));
      say("ok", `Asked as ${got.qid}; its answer will be highlighted below.`);
      $("text").value = "";
      if (picture) drawQuestions();
      return;
    }
    const lines = (got.problems || []).map((p) => `${p.field}: ${p.reason}`);
    say("error", `${got.error || `refused (HTTP ${r.status})`}${lines.length ? "\n" + lines.join("\n") : ""}`);
  }

  async function start() {
    takeToken();
    try {
      const info = await (await fetch("/api/info")).json();
      priv = Boolean(info.private);
    } catch (err) {
      priv = false;
    }
    $("ask").addEventListener("submit", ask);
    connect();
    setInterval(tickClock, 250);
  }

  start();
})();
