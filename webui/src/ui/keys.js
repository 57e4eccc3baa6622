// Keyboard shortcuts (listed in the help dialog and docs/webui.md).

const EDITABLE = new Set(["INPUT", "SELECT", "TEXTAREA"]);

/** Bind the workstation's keys to `actions`; typing in a field only ever triggers Escape. */
export function bindKeys(actions) {
  document.addEventListener("keydown", (ev) => {
    if (ev.ctrlKey || ev.metaKey || ev.altKey) return;
    const target = ev.target;
    const typing = target && (EDITABLE.has(target.tagName) || target.isContentEditable);
    if (ev.key === "Escape") {
      actions.escape();
      if (typing) target.blur();
      return;
    }
    if (typing || document.querySelector("dialog[open]")) {
      if (ev.key === "?" && document.getElementById("help").open) actions.help();
      return;
    }
    const map = {
      "?": actions.help,
      "/": actions.filter,
      j: actions.next,
      k: actions.previous,
      f: actions.focus,
      Enter: actions.enter,
      c: actions.camera,
      "+": actions.zoomIn,
      "=": actions.zoomIn,
      "-": actions.zoomOut,
      p: actions.point,
      x: actions.stopTrack,
      a: actions.asset,
      A: actions.acknowledge,
      z: actions.zone,
      m: actions.measure,
      g: actions.search,
    };
    const fn = map[ev.key];
    if (!fn) return;
    ev.preventDefault();
    fn();
  });
}
