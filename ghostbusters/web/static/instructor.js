// The instructor's page: polls the class's live state and draws it with plain DOM and a canvas;
// "Next game" posts the chosen setup. The token is this page's URL fragment (#token), sent in a
// header, never in a URL; the server renders nothing here and trusts nothing from here but the
// token and a choice among its own lists.
"use strict";

const TOKEN = decodeURIComponent(location.hash.slice(1));
const POLL_MS = 1000;
const KEYS = ["mode", "layout", "ghosts", "sensor", "inference"];
let choicesShown = "";

function $(id) { return document.getElementById(id); }

function headers(extra) {
  return Object.assign({"X-Class-Token": TOKEN}, extra || {});
}

function cell(row, text, cls) {
  const td = row.insertCell();
  td.textContent = text;
  if (cls) td.className = cls;
  return td;
}

function fillTable(id, rows, columns) {
  const body = $(id).tBodies[0];
  body.replaceChildren();
  for (const r of rows) {
    const tr = body.insertRow();
    for (const [key, cls] of columns) cell(tr, String(r[key]), cls ? r[key] : "");
  }
}

// A bar chart of counts[i] = how many finished games had i of something.
function histogram(canvas, counts, colour) {
  const g = canvas.getContext("2d");
  const w = canvas.width, h = canvas.height, pad = 22;
  g.clearRect(0, 0, w, h);
  g.fillStyle = "#a0a0b0";
  g.font = "11px system-ui, sans-serif";
  if (!counts.length) { g.fillText("no finished game yet", pad, h / 2); return; }
  const top = Math.max(...counts), n = counts.length;
  const bw = Math.min(56, (w - 2 * pad) / n);  // a few bins stay bars, not blocks
  const left = (w - n * bw) / 2;
  g.textAlign = "center";
  for (let i = 0; i < n; i++) {
    const bh = top ? (h - 2 * pad) * counts[i] / top : 0;
    const mid = left + (i + .5) * bw;
    g.fillStyle = colour;
    g.fillRect(left + i * bw + 3, h - pad - bh, Math.max(1, bw - 6), bh);
    g.fillStyle = "#d8d8e0";
    g.fillText(String(i), mid, h - pad + 13);
    if (counts[i]) g.fillText(String(counts[i]), mid, h - pad - bh - 3);
  }
}

function showChoices(state) {
  const key = JSON.stringify([state.choices, state.setup]);
  if (key === choicesShown) return;
  choicesShown = key;
  const box = $("choices");
  box.replaceChildren();
  for (const k of KEYS) {
    const names = Array.from(new Set([state.setup[k], ...(state.choices[k] || [])]))
      .filter((v) => v !== undefined && v !== null);
    if (!names.length) continue;
    const label = document.createElement("label");
    label.textContent = k + " ";
    const select = document.createElement("select");
    select.name = k;
    for (const v of names) {
      const o = document.createElement("option");
      o.value = o.textContent = v;
      o.selected = v === state.setup[k];
      select.append(o);
    }
    label.append(select);
    box.append(label);
  }
}

function show(state) {
  $("class").textContent = state.class;
  $("playing").textContent = state.playing;
  $("joined").textContent = state.joined;
  $("finished").textContent = state.results.length;
  $("game").textContent = state.game;
  $("seed").textContent = state.seed;
  $("setup").textContent = KEYS.filter((k) => state.setup[k] !== undefined)
    .map((k) => k + " " + state.setup[k]).join(" \u00b7 ");
  fillTable("students", state.students,
    [["name"], ["status", true], ["turn"], ["score"], ["finished"]]);
  for (const r of state.results) r.time = r.ended.slice(11, 19);  // HH:MM:SS of the UTC stamp
  fillTable("results", state.results,
    [["student"], ["score"], ["won"], ["turns"], ["caught"], ["missed"], ["seed"], ["time"]]);
  histogram($("hist-caught"), state.histogram.caught, "#60a0e0");
  histogram($("hist-missed"), state.histogram.missed, "#e07060");
  showChoices(state);
}

async function poll() {
  try {
    const r = await fetch("/class/state", {headers: headers(), cache: "no-store"});
    if (r.status === 403) { $("status").textContent = "not the instructor's link (wrong token)"; return; }
    if (!r.ok) throw new Error("HTTP " + r.status);
    show(await r.json());
    $("status").textContent = "live";
  } catch (e) {
    $("status").textContent = "server unreachable; retrying\u2026";
  }
  setTimeout(poll, POLL_MS);
}

$("next-form").addEventListener("submit", async (ev) => {
  ev.preventDefault();
  const setup = {};
  for (const s of $("choices").querySelectorAll("select")) setup[s.name] = s.value;
  const seedText = $("next-seed").value.trim();
  const body = {setup: setup, seed: seedText === "" ? null : Number(seedText)};
  $("next-status").textContent = "starting\u2026";
  try {
    const r = await fetch("/class/next", {method: "POST", body: JSON.stringify(body),
      headers: headers({"Content-Type": "application/json"})});
    const answer = await r.json();
    $("next-status").textContent = r.ok ? "game " + answer.game + " started for "
      + answer.restarted + " tab(s)" : answer.error;
    $("next-seed").value = "";
  } catch (e) {
    $("next-status").textContent = "server unreachable";
  }
});

poll();
