// The replay page's script: it picks the engine's PNG patches for the shown turn and toggles
// and draws them in order on the canvas (see ghostbusters/web/replay_page.py); it draws
// nothing of its own. Text from the record is set as textContent only, never as HTML.
"use strict";
(function () {
  const data = JSON.parse(document.getElementById("replay-data").textContent);
  const $ = (id) => document.getElementById(id);
  const canvas = $("frame");
  canvas.width = data.width;
  canvas.height = data.height;
  const ctx = canvas.getContext("2d");
  const last = data.turns - 1;
  const state = { turn: 0, view: "filtered", lastOn: "filtered", viterbi: false, ghosts: false,
                  playing: false, fps: data.fps.start };

  // Decoded patches, most recently used last; older ones are dropped (the GC frees them).
  const KEEP = 600;
  const bitmaps = new Map();
  function bitmap(band) {
    const key = band[4];
    let p = bitmaps.get(key);
    if (p) {
      bitmaps.delete(key);
    } else {
      const text = atob(data.images[key]);
      const bytes = new Uint8Array(text.length);
      for (let i = 0; i < text.length; i++) bytes[i] = text.charCodeAt(i);
      // No colour management: the pixels drawn are the PNG's, as the engine wrote them.
      p = createImageBitmap(new Blob([bytes], { type: "image/png" }),
                            { colorSpaceConversion: "none", premultiplyAlpha: "none" });
    }
    bitmaps.set(key, p);
    if (bitmaps.size > KEEP) bitmaps.delete(bitmaps.keys().next().value);
    return p;
  }

  const whole = {};
  for (const [view, image] of Object.entries(data.static)) whole[view] = [0, 0, data.width, data.height, image];
  function layers() {
    const turn = data.patches[state.view][state.turn];
    const out = [[whole[state.view]], turn.base];
    if (state.viterbi) out.push(turn.v);
    if (state.ghosts && data.truth) {
      out.push(turn.g);
      if (state.viterbi) out.push(turn.vg);
    }
    return out.flat();
  }

  let drawing = 0;
  async function draw() {
    const token = ++drawing;
    const bands = layers();
    const images = await Promise.all(bands.map(bitmap));
    if (token !== drawing) return; // a newer turn or toggle is being drawn
    bands.forEach((band, i) => ctx.drawImage(images[i], band[0], band[1]));
    document.body.dataset.shown =
      [state.turn, state.view, Number(state.viterbi), Number(state.ghosts)].join(",");
  }

  function cell(row, text) {
    const td = document.createElement(row.parentNode && row.parentNode.tagName === "THEAD" ? "th" : "td");
    td.textContent = text;
    row.appendChild(td);
  }

  // -- the text: facts, keys, the readings table ------------------------------------------
  for (const [k, v] of data.facts) {
    const tr = $("facts").insertRow();
    cell(tr, k);
    cell(tr, v);
  }
  for (const [k, v] of data.keys) {
    const tr = $("keys").insertRow();
    cell(tr, k);
    cell(tr, v);
  }
  $("filtered-name").textContent = "filtered (" + data.inference + ")";
  const head = $("rows").tHead.insertRow();
  ["turn", "Pacman", "score"].concat(Array.from({ length: data.ghosts }, (_, g) => "ghost " + (g + 1)))
    .forEach((t) => cell(head, t));
  const body = $("rows").tBodies[0];
  data.rows.forEach((r, t) => {
    const tr = body.insertRow();
    tr.dataset.turn = t;
    [String(t), r.pacman, String(r.score)].concat(r.readings).forEach((x) => cell(tr, x));
    tr.addEventListener("click", () => { stop(); seek(t); });
  });
  if (!data.truth) {
    $("ghosts").disabled = true;
    $("ghosts").parentNode.title = "this record keeps no true ghost cells";
  }
  $("turn").max = String(last);

  function showText() {
    const r = data.rows[state.turn];
    $("turn-label").textContent = "turn " + state.turn + " of " + last;
    $("now-turn").textContent = "turn " + state.turn + ": Pacman " + r.pacman + ", score " + r.score;
    const ol = $("now-readings");
    ol.textContent = "";
    r.readings.forEach((reading, g) => {
      const li = document.createElement("li");
      li.dataset.ghost = g;
      li.dataset.reading = reading;
      li.textContent = "ghost " + (g + 1) + ": " + reading;
      ol.appendChild(li);
    });
    const old = body.querySelector("tr.current");
    if (old) old.classList.remove("current");
    const row = body.rows[state.turn];
    row.classList.add("current");
    const box = $("turns-scroll");
    if (row.offsetTop < box.scrollTop || row.offsetTop + row.offsetHeight > box.scrollTop + box.clientHeight) {
      box.scrollTop = row.offsetTop - box.clientHeight / 2;
    }
    $("turn").value = String(state.turn);
    $("play").textContent = state.playing ? "pause" : "play";
    $("speed").textContent = state.fps.toPrecision(3).replace(/\.?0+$/, "") + " turns/s";
    document.querySelector('input[name=view][value="' + state.view + '"]').checked = true;
    $("viterbi").checked = state.viterbi;
    $("ghosts").checked = state.ghosts;
  }

  function update() {
    showText();
    draw();
  }

  // -- what the keys and controls do (the replay window's keys) ---------------------------
  function seek(t) {
    state.turn = Math.max(0, Math.min(last, t));
    update();
  }
  let timer = null;
  function stop() {
    state.playing = false;
    if (timer !== null) clearTimeout(timer);
    timer = null;
  }
  function tick() {
    if (state.turn >= last) { stop(); update(); return; }
    seek(state.turn + 1);
    timer = setTimeout(tick, 1000 / state.fps);
  }
  function togglePlay() {
    if (state.playing) { stop(); update(); return; }
    state.playing = true;
    if (state.turn >= last) state.turn = 0; // play again from the start
    update();
    timer = setTimeout(tick, 1000 / state.fps);
  }
  function speed(faster) {
    const f = faster ? state.fps * data.fps.step : state.fps / data.fps.step;
    state.fps = Math.max(data.fps.min, Math.min(data.fps.max, f));
    update();
  }
  function setView(view) {
    if (view !== "off") state.lastOn = view;
    state.view = view;
    update();
  }
  const keys = {
    ArrowRight: () => { stop(); seek(state.turn + 1); },
    ".": () => { stop(); seek(state.turn + 1); },
    ArrowLeft: () => { stop(); seek(state.turn - 1); },
    ",": () => { stop(); seek(state.turn - 1); },
    Home: () => seek(0),
    End: () => seek(last),
    " ": togglePlay,
    p: togglePlay,
    "+": () => speed(true),
    "=": () => speed(true),
    "-": () => speed(false),
    s: () => setView(state.view === "smoothed" ? "filtered" : "smoothed"),
    b: () => setView(state.view === "off" ? state.lastOn : "off"),
    v: () => { state.viterbi = !state.viterbi; update(); },
    g: () => { if (data.truth) { state.ghosts = !state.ghosts; update(); } },
  };
  document.addEventListener("keydown", (e) => {
    if (e.ctrlKey || e.metaKey || e.altKey) return;
    const act = keys[e.key] || keys[e.key.toLowerCase()];
    if (!act) return;
    e.preventDefault(); // the slider or a button would take the key a second time
    act();
  });
  $("first").onclick = () => { stop(); seek(0); };
  $("prev").onclick = keys.ArrowLeft;
  $("play").onclick = togglePlay;
  $("next").onclick = keys.ArrowRight;
  $("last").onclick = () => { stop(); seek(last); };
  $("turn").oninput = (e) => { stop(); seek(Number(e.target.value)); };
  document.querySelectorAll("input[name=view]").forEach((r) => { r.onchange = () => setView(r.value); });
  $("viterbi").onchange = (e) => { state.viterbi = e.target.checked; update(); };
  $("ghosts").onchange = (e) => { state.ghosts = e.target.checked; update(); };
  update();
}());
