// The page of `ghostbusters serve`: it draws the frames the server's renderer made and sends
// back what the player does. The rules, the keys' meanings, the help and the drawing are all
// the server's (the pygame view itself); this file only translates browser events into the
// pygame key names and canvas pixels the view's own handlers take.
"use strict";

const TOKEN = "ghostbusters-token";  // sessionStorage: one game per tab, kept over a reload
// Browser key codes -> pygame key names (the layout-independent keys; letters and digits below).
const CODE_NAMES = {
  ArrowUp: "up", ArrowDown: "down", ArrowLeft: "left", ArrowRight: "right", Space: "space",
  Enter: "return", NumpadEnter: "enter", Escape: "escape", Home: "home", End: "end",
  NumpadAdd: "[+]", NumpadSubtract: "[-]", BracketLeft: "[", BracketRight: "]", Equal: "=",
  Minus: "-", Period: ".", Comma: ",", Slash: "/", Semicolon: ";", Quote: "'", Backquote: "`",
  Backslash: "\\", Tab: "tab", Backspace: "backspace",
};
// The words a key table's labels use for keys, as pygame names (for the buttons).
const LABEL_NAMES = { Space: "space", Enter: "return", Esc: "escape", Home: "home", End: "end",
                      Right: "right", Left: "left" };

const canvas = document.getElementById("board");
const ctx = canvas.getContext("2d");
const statusLine = document.getElementById("status");
const notice = document.getElementById("notice");
// What a test (or a curious reader) can look at: the last state, frames drawn so far.
const gb = window.ghostbusters = { state: null, drawn: null, frames: 0, welcome: null, closed: null };

let ws = null;
let drawing = Promise.resolve();
let pendingState = null;
let retries = 0;
let fitted = false;  // the first frame was checked against the page's room

function send(message) {
  if (ws && ws.readyState === WebSocket.OPEN) ws.send(JSON.stringify(message));
}

function pygameName(event) {
  const code = event.code || "";
  if (CODE_NAMES[code]) return CODE_NAMES[code];
  if (code.startsWith("Key")) return code.slice(3).toLowerCase();
  if (code.startsWith("Digit")) return code.slice(5);
  if (code.startsWith("Numpad") && /^[0-9]$/.test(code.slice(6))) return `[${code.slice(6)}]`;
  return event.key.length === 1 ? event.key.toLowerCase() : null;
}

function pressKey(name, char, shift) {
  send({ kind: "key", name, char, shift });
}

function showStatus(s) {
  const parts = [];
  if (s.turn !== null) parts.push(`turn ${s.turn}`);
  if (s.score !== null) parts.push(`score ${s.score}`);
  if (s.seed !== null) parts.push(`seed ${s.seed}`);
  if (s.result) parts.push(s.result.text);
  statusLine.textContent = parts.join("  \u00b7  ");
}

function onFrame(blob) {
  const state = pendingState;
  drawing = drawing.then(() => createImageBitmap(blob)).then((bitmap) => {
    if (canvas.width !== bitmap.width || canvas.height !== bitmap.height) {
      canvas.width = bitmap.width;
      canvas.height = bitmap.height;
    }
    ctx.drawImage(bitmap, 0, 0);
    bitmap.close();
    gb.frames += 1;
    gb.drawn = state;
    const [w, h] = room();
    if (!fitted && (canvas.width > w || canvas.height > h)) fitToRoom();  // as a small window
    fitted = true;
  });
}

function keyButtons(rows) {
  // Per row of the view's key table: a button for each key its label names ("G", "[ / ]",
  // "Shift+D"...), which presses that key, then what the row does.
  const nav = document.getElementById("keys");
  nav.replaceChildren();
  for (const row of rows) {
    if (!row.label) continue;
    const group = document.createElement("span");
    group.className = "row";
    for (const part of row.label.split(" / ")) {
      let key = null;
      if (LABEL_NAMES[part]) key = [LABEL_NAMES[part], "", false];
      else if (/^Shift\+.$/.test(part)) key = [part.slice(6).toLowerCase(), part.slice(6), true];
      else if (part.length === 1) key = [part.toLowerCase(), part.toLowerCase(), false];
      if (!key) continue;
      const button = document.createElement("button");
      button.type = "button";
      button.textContent = part;
      button.title = row.action;
      button.addEventListener("click", () => { pressKey(...key); canvas.focus(); });
      group.append(button);
    }
    if (!group.childElementCount) continue;
    group.append(row.action);
    nav.append(group);
    if (row.method === "arm") {  // what the session makes of a shift-click (session.py)
      const note = document.createElement("span");
      note.className = "row";
      note.textContent = "Shift+click: bust at once";
      nav.append(note);
    }
  }
}

// A classroom's student URL (?join=CODE): the code goes on to /ws; the tab asks once for a name.
const JOIN = new URLSearchParams(location.search).get("join");
function studentName() {
  if (!JOIN) return "";
  let name = sessionStorage.getItem("ghostbusters-name");
  if (name === null) {
    name = (window.prompt("Your name, as the class will see it:") || "")
      .replace(/[\p{C}\p{Z}]/gu, " ").trim().slice(0, 40);
    sessionStorage.setItem("ghostbusters-name", name);
  }
  return name;
}

function connect() {
  const scheme = location.protocol === "https:" ? "wss:" : "ws:";
  ws = new WebSocket(`${scheme}//${location.host}/ws${JOIN ? "?join=" + encodeURIComponent(JOIN) : ""}`);
  ws.binaryType = "blob";
  ws.onopen = () => {
    send({ kind: "hello", token: sessionStorage.getItem(TOKEN), name: studentName() });
  };
  ws.onmessage = (event) => {
    if (typeof event.data !== "string") { onFrame(event.data); return; }
    const message = JSON.parse(event.data);
    if (message.kind === "welcome") {
      retries = 0;
      gb.welcome = message;
      sessionStorage.setItem(TOKEN, message.token);
      keyButtons(message.keys);
    } else if (message.kind === "state") {
      gb.state = pendingState = message;
      showStatus(message);
      if (!message.frame) drawing = drawing.then(() => { gb.drawn = message; });
    } else if (message.kind === "bye") {
      sessionStorage.removeItem(TOKEN);
      notice.textContent = message.reason;
      notice.hidden = false;
    }
  };
  ws.onclose = (event) => {
    gb.closed = { code: event.code, reason: event.reason };
    if ((event.code === 1006 || event.code === 1001) && retries < 3 && !gb.unloading) {
      retries += 1;
      setTimeout(connect, 500 * retries);  // a dropped network: the token resumes the game
      return;
    }
    if (notice.hidden) {
      notice.textContent = `disconnected${event.reason ? ": " + event.reason : ""}; reload the page`;
      notice.hidden = false;
    }
  };
}

function canvasPos(event) {
  const box = canvas.getBoundingClientRect();
  return [Math.floor((event.clientX - box.left) * canvas.width / box.width),
          Math.floor((event.clientY - box.top) * canvas.height / box.height)];
}

document.addEventListener("keydown", (event) => {
  if (event.ctrlKey || event.metaKey || event.altKey) return;  // the browser's shortcuts
  const name = pygameName(event);
  if (!name) return;
  event.preventDefault();
  pressKey(name, event.key.length === 1 ? event.key : "", event.shiftKey);
});

let held = 0;  // the button held down (pygame numbering), 0 if none
let lastMove = 0;
canvas.addEventListener("mousedown", (event) => {
  if (event.button > 2) return;  // a mouse's back / forward buttons: the board has no use for them
  canvas.focus();
  held = event.button + 1;
  const [x, y] = canvasPos(event);
  send({ kind: "mouse", action: "down", x, y, button: held, shift: event.shiftKey });
  event.preventDefault();
});
canvas.addEventListener("mousemove", (event) => {
  const now = performance.now();
  if (!held || now - lastMove < 30) return;  // a drag pans: ~30 messages a second
  lastMove = now;
  const [x, y] = canvasPos(event);
  send({ kind: "mouse", action: "move", x, y, button: held, shift: event.shiftKey });
});
window.addEventListener("mouseup", (event) => {
  if (!held) return;
  const [x, y] = canvasPos(event);
  send({ kind: "mouse", action: "up", x, y, button: held, shift: event.shiftKey });
  held = 0;
});
canvas.addEventListener("contextmenu", (event) => event.preventDefault());
let wheel = 0;  // the scroll not yet sent, and when the last step went
let lastWheel = 0;
canvas.addEventListener("wheel", (event) => {
  event.preventDefault();
  wheel += event.deltaY;  // a sideways scroll adds nothing
  const now = performance.now();
  if (wheel === 0 || now - lastWheel < 30) return;  // a trackpad's stream: a step each 30 ms
  lastWheel = now;
  const [x, y] = canvasPos(event);
  send({ kind: "wheel", x, y, dy: wheel < 0 ? 1 : -1 });
  wheel = 0;
}, { passive: false });

function room() {
  // The page's room for the board: the window less the header and the key buttons.
  const used = document.querySelector("header").offsetHeight +
    document.getElementById("keys").offsetHeight + 8;
  return [Math.max(100, window.innerWidth), Math.max(100, window.innerHeight - used)];
}

function fitToRoom() {
  const [w, h] = room();
  send({ kind: "resize", w, h });
}

let resizing = 0;
window.addEventListener("resize", () => {
  // As a resized window: the view refits its cells to the room the page has.
  clearTimeout(resizing);
  resizing = setTimeout(fitToRoom, 200);
});
window.addEventListener("beforeunload", () => { gb.unloading = true; });

studentName();  // before the connection opens: a prompt would hold up its hello
connect();
canvas.focus();
