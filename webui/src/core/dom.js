// Safe DOM building: text goes through textContent, never through HTML parsing.

/**
 * Create an element. `props`: class (string), text (string), title, attrs ({name: value} set with
 * setAttribute; never "style" or "on*"), dataset, on ({event: handler}). Children: nodes or strings.
 */
export function el(tag, props = {}, ...children) {
  const node = document.createElement(tag);
  if (props.class) node.className = props.class;
  if (props.text !== undefined && props.text !== null) node.textContent = String(props.text);
  if (props.title) node.title = String(props.title);
  if (props.attrs) {
    for (const [name, value] of Object.entries(props.attrs)) {
      if (name === "style" || name.startsWith("on")) throw new Error(`refusing attribute ${name}`);
      if (value === false || value === null || value === undefined) continue;
      node.setAttribute(name, value === true ? "" : String(value));
    }
  }
  if (props.dataset) for (const [k, v] of Object.entries(props.dataset)) node.dataset[k] = String(v);
  if (props.on) for (const [ev, fn] of Object.entries(props.on)) node.addEventListener(ev, fn);
  for (const child of children) {
    if (child === null || child === undefined || child === false) continue;
    node.append(typeof child === "string" ? document.createTextNode(child) : child);
  }
  return node;
}

/** Remove every child of `node`. */
export function clear(node) {
  while (node.firstChild) node.removeChild(node.firstChild);
}

/** Replace the text of `node` only when it changed (cheap for lists redrawn every second). */
export function setText(node, text) {
  const value = String(text);
  if (node.textContent !== value) node.textContent = value;
}

/** Add or remove a class. */
export function toggle(node, cls, on) {
  node.classList.toggle(cls, Boolean(on));
}
