// The browser as the device check sees it (issue 17). The welcome page sends this measurement
// with Start, and the server decides (backend/study/definitions/device.py::device_problem);
// the same words here only warn at once on the welcome page. "Touch-only" means what the
// server means: no fine pointer (mouse, trackpad, pen) anywhere, and a touch screen or a
// coarse pointer. The game pages word their controls for it ("Tap an arrow" instead of
// "arrow keys").

const matches = (query) => window.matchMedia(query).matches;

/** What the server's DeviceInfo holds: the window in CSS pixels and the pointers. */
export function measureDevice() {
  const pointer = matches("(pointer: fine)") ? "fine" : matches("(pointer: coarse)") ? "coarse" : "none";
  return {
    width: Math.round(window.innerWidth),
    height: Math.round(window.innerHeight),
    pointer,
    any_fine_pointer: matches("(any-pointer: fine)"),
    touch: (navigator.maxTouchPoints || 0) > 0,
    hover: matches("(hover: hover)"),
  };
}

export function touchOnly(device = measureDevice()) {
  return !device.any_fine_pointer && (device.touch || device.pointer === "coarse");
}

/** Why a study with `policy` ({minWidth, minHeight, smallScreen, keyboard, pointer}) will not
 * take `device`; null when it will. The server's sentences, word for word. */
export function deviceProblem(policy, device) {
  const reasons = [];
  if (policy.smallScreen === "refuse"
      && (device.width < policy.minWidth || device.height < policy.minHeight)) {
    reasons.push(`This study needs a window at least ${policy.minWidth} x ${policy.minHeight} pixels; yours is ${device.width} x ${device.height}.`);
  }
  if (policy.pointer === "fine" && !device.any_fine_pointer) {
    const has = touchOnly(device) ? "only a touch screen" : "no mouse or trackpad";
    reasons.push(`This study needs a mouse or a trackpad; this device has ${has}.`);
  } else if (policy.keyboard === "required" && touchOnly(device)) {
    reasons.push("This study needs a keyboard; this device seems to have only a touch screen.");
  }
  return reasons.length ? reasons.join(" ") : null;
}

/** On a touch-only device, every element with data-touch-text says that instead. */
export function applyTouchWording(root = document) {
  if (!touchOnly()) return;
  for (const node of root.querySelectorAll("[data-touch-text]")) node.textContent = node.dataset.touchText;
}
