// Tiny DOM helpers (no framework): element builder, number inputs, a confirm dialog, toasts.

export function el(tag, attrs = {}, ...children) {
  const node = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (v === undefined || v === null || v === false) continue;
    if (k === "class") node.className = v;
    else if (k === "dataset") Object.assign(node.dataset, v);
    else if (k.startsWith("on") && typeof v === "function") node.addEventListener(k.slice(2), v);
    else if (v === true) node.setAttribute(k, "");
    else node.setAttribute(k, String(v));
  }
  for (const child of children.flat()) {
    if (child === undefined || child === null || child === false) continue;
    node.append(child instanceof Node ? child : document.createTextNode(String(child)));
  }
  return node;
}

export function $(selector, root = document) {
  return root.querySelector(selector);
}

// A labelled number input; onChange(value) fires with a finite number (or null when blank
// and `allowBlank`).
export function numberField(label, value, onChange, { step = 0.1, min, max, allowBlank = false, name, digits = 4 } = {}) {
  const input = el("input", {
    type: "number",
    step,
    min,
    max,
    name,
    value: value === null || value === undefined ? "" : +(+value).toFixed(digits),
    placeholder: allowBlank ? "default" : undefined,
  });
  input.addEventListener("change", () => {
    if (input.value.trim() === "" && allowBlank) return onChange(null);
    const v = Number(input.value);
    if (Number.isFinite(v)) onChange(v);
  });
  return el("label", { class: "field" }, el("span", {}, label), input);
}

export function selectField(label, value, options, onChange, { name } = {}) {
  const select = el(
    "select",
    { name },
    options.map(([v, text]) => el("option", { value: v, selected: v === value }, text)),
  );
  select.addEventListener("change", () => onChange(select.value));
  return el("label", { class: "field" }, el("span", {}, label), select);
}

// Promise<boolean>: an in-page confirmation (works offline and in headless tests).
export function confirmDialog(message, { okText = "Confirm", danger = true } = {}) {
  return new Promise((resolve) => {
    const close = (answer) => {
      backdrop.remove();
      document.removeEventListener("keydown", onKey, true);
      resolve(answer);
    };
    const onKey = (ev) => {
      if (ev.key === "Escape") {
        ev.stopPropagation();
        close(false);
      } else if (ev.key === "Enter") {
        ev.stopPropagation();
        close(true);
      }
    };
    const ok = el("button", { class: danger ? "danger" : "primary", id: "confirm-ok", onclick: () => close(true) }, okText);
    const backdrop = el(
      "div",
      { class: "modal-backdrop", role: "dialog", "aria-modal": "true" },
      el(
        "div",
        { class: "modal" },
        el("p", {}, message),
        el("div", { class: "modal-buttons" }, el("button", { onclick: () => close(false) }, "Cancel"), ok),
      ),
    );
    document.body.append(backdrop);
    document.addEventListener("keydown", onKey, true);
    ok.focus();
  });
}

export function toast(message, kind = "info", ms = 4000) {
  let box = $("#toasts");
  if (!box) {
    box = el("div", { id: "toasts" });
    document.body.append(box);
  }
  const t = el("div", { class: `toast ${kind}` }, message);
  box.append(t);
  setTimeout(() => t.remove(), ms);
}

export function download(filename, text, type = "application/json") {
  const url = URL.createObjectURL(new Blob([text], { type }));
  const a = el("a", { href: url, download: filename });
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 1000);
}
