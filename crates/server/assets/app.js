// consor's page: build a scene, send it to /v1/arrange, show what came back.
"use strict";

const state = { bins: [], table: [], placed: new Map(), rules: {} }; // bins: [{name, items: [{name, placed?}]}]; rules: bin → what it holds
const $ = (id) => document.getElementById(id);
let dragged = null; // {from: binName|"" , index}

function el(tag, attrs = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === "class") e.className = v;
    else if (k.startsWith("on")) e.addEventListener(k.slice(2), v);
    else e.setAttribute(k, v);
  }
  for (const c of children) e.append(c);
  return e;
}

function listOf(bin) {
  return bin === "" ? state.table : state.bins.find((b) => b.name === bin).items;
}

function move(from, index, to) {
  const [item] = listOf(from).splice(index, 1);
  delete item.placed;
  listOf(to).push(item);
  state.rules = {};
  render();
}

function itemView(item, bin, index) {
  const li = el("li", { class: "item" + (item.placed ? " placed" : ""), draggable: "true", "data-object": item.name });
  li.addEventListener("dragstart", (ev) => { dragged = { from: bin, index }; ev.dataTransfer.setData("text/plain", item.name); });
  li.append(el("span", { class: "name" }, item.name));
  if (item.placed) {
    const p = item.placed;
    const why = (p.because.length ? "like " + p.because.join(", ") + ": " : "") + p.principle;
    li.title = why;
    li.append(el("span", { class: "badge", title: why }, p.probability == null ? "new" : Math.round(p.probability * 100) + "%"));
  }
  const select = el("select", { "aria-label": "Move " + item.name + " to" });
  select.append(el("option", { value: "" }, "table"));
  for (const b of state.bins) select.append(el("option", { value: b.name }, b.name));
  select.value = bin;
  select.addEventListener("change", () => move(bin, index, select.value));
  li.append(select);
  li.append(el("button", { type: "button", "aria-label": "Remove " + item.name, onclick: () => { listOf(bin).splice(index, 1); render(); } }, "×"));
  return li;
}

function dropTarget(box, bin) {
  box.addEventListener("dragover", (ev) => { ev.preventDefault(); box.classList.add("over"); });
  box.addEventListener("dragleave", () => box.classList.remove("over"));
  box.addEventListener("drop", (ev) => {
    ev.preventDefault();
    box.classList.remove("over");
    if (dragged && dragged.from !== bin) move(dragged.from, dragged.index, bin);
    dragged = null;
  });
}

function render() {
  const bins = $("bins");
  bins.replaceChildren();
  for (const b of state.bins) {
    const box = el("div", { class: "bin", "data-bin": b.name, "aria-label": "bin " + b.name });
    const remove = el("button", { type: "button", "aria-label": "Remove bin " + b.name, onclick: () => {
      state.table.push(...b.items.map((i) => ({ name: i.name })));
      state.bins = state.bins.filter((x) => x !== b);
      render();
    } }, "×");
    box.append(el("h3", {}, el("span", {}, b.name), remove));
    if (state.rules[b.name]) box.append(el("p", { class: "rule", title: "what consor read off the objects in " + b.name }, "holds " + state.rules[b.name]));
    const ul = el("ul", { class: "items" });
    b.items.forEach((item, i) => ul.append(itemView(item, b.name, i)));
    box.append(ul);
    dropTarget(box, b.name);
    bins.append(box);
  }
  const table = $("table").querySelector(".items");
  table.replaceChildren();
  state.table.forEach((item, i) => table.append(itemView(item, "", i)));
  const target = $("object-target");
  const keep = target.value;
  target.replaceChildren(el("option", { value: "" }, "the table"));
  for (const b of state.bins) target.append(el("option", { value: b.name }, b.name));
  target.value = state.bins.some((b) => b.name === keep) ? keep : "";
}

function scene() {
  const s = {};
  for (const b of state.bins) s[b.name] = b.items.map((i) => i.name);
  s.table = state.table.map((i) => i.name);
  return { scene: s };
}

function showError(message) {
  const box = $("error");
  box.textContent = message;
  box.hidden = !message;
}

async function post(path, body) {
  const response = await fetch(path, { method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body) });
  if (!response.ok) {
    let message = response.status + " " + response.statusText;
    try { message = (await response.json()).error || message; } catch (_) { /* not JSON */ }
    throw new Error(message);
  }
  return response;
}

async function putAway() {
  showError("");
  $("questions").replaceChildren();
  $("explanations").replaceChildren();
  if (!state.bins.length) return showError("Add a bin first.");
  if (!state.table.length) return showError("Nothing is on the table to put away.");
  const ask = parseFloat($("ask-below").value);
  const body = scene();
  if (!Number.isNaN(ask) && ask > 0) body.ask_below = Math.min(1, ask);
  $("status").textContent = "Putting away…";
  try {
    const answer = await (await post("/v1/arrange", body)).json();
    state.rules = answer.rules || {};
    for (const p of answer.placements) {
      const i = state.table.findIndex((t) => t.name === p.object);
      if (i < 0) continue;
      const [item] = state.table.splice(i, 1);
      item.placed = p;
      state.bins.find((b) => b.name === String(p.container)).items.push(item);
      const pct = p.probability == null ? "" : " (" + Math.round(p.probability * 100) + "% sure)";
      const because = p.because.length ? ", like " + p.because.join(", ") : "";
      $("explanations").append(el("li", { "data-object": p.object }, p.object + " → " + p.container + pct + because + ": " + p.principle));
    }
    for (const q of answer.ask) {
      const box = el("div", { class: "question", "data-object": q.object }, el("p", {}, q.question));
      for (const option of q.options) {
        box.append(el("button", { type: "button", onclick: () => {
          const i = state.table.findIndex((t) => t.name === q.object);
          if (i >= 0) move("", i, String(option));
          box.remove();
        } }, String(option)));
      }
      $("questions").append(box);
    }
    render();
    const asked = answer.ask.length ? "; " + answer.ask.length + " to ask you about" : "";
    $("status").textContent = answer.placements.length + " put away" + asked + ".";
  } catch (e) {
    $("status").textContent = "";
    showError(e.message);
  }
}

async function downloadSvg() {
  showError("");
  try {
    const svg = await (await post("/v1/draw", Object.assign({ title: "my scene" }, scene()))).blob();
    const a = el("a", { href: URL.createObjectURL(svg), download: "scene.svg" });
    document.body.append(a);
    a.click();
    a.remove();
  } catch (e) {
    showError(e.message);
  }
}

$("bin-form").addEventListener("submit", (ev) => {
  ev.preventDefault();
  const name = $("bin-name").value.trim();
  if (!name) return;
  if (name.toLowerCase() === "table") return showError("\"table\" is where objects wait; give the bin another name.");
  if (state.bins.some((b) => b.name === name)) return showError("There is already a bin called " + name + ".");
  showError("");
  state.bins.push({ name, items: [] });
  $("bin-name").value = "";
  render();
  $("bin-name").focus();
});

$("object-form").addEventListener("submit", (ev) => {
  ev.preventDefault();
  const name = $("object-name").value.trim();
  if (!name) return;
  listOf($("object-target").value).push({ name });
  $("object-name").value = "";
  render();
  $("object-name").focus();
});

$("example").addEventListener("click", () => {
  const items = (xs) => xs.map((name) => ({ name }));
  state.bins = [
    { name: "pantry", items: items(["Folgers instant coffee", "rice", "canned tomatoes"]) },
    { name: "fridge shelf", items: items(["Greek yogurt", "cheddar cheese"]) },
    { name: "top drawer", items: items(["fork", "soup spoon"]) },
  ];
  state.table = items(["oat milk", "ground coffee", "butter knife", "black beans", "teaspoon", "mozzarella"]);
  render();
});
$("clear").addEventListener("click", () => { state.bins = []; state.table = []; render(); });
$("put-away").addEventListener("click", putAway);
$("download-svg").addEventListener("click", downloadSvg);
dropTarget($("table"), "");
render();
