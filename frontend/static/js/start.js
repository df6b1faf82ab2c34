// Works without JavaScript (then nothing is measured and the device is not checked); with
// it, a double click cannot send the form twice, the form carries the browser's measurement
// (device.js) and the page warns at once when the study will not take this device.
import { measureDevice, deviceProblem } from "/static/js/device.js";

const form = document.getElementById("start-form");
const button = document.getElementById("start");
const warning = document.getElementById("device-warning");
const warningReason = document.getElementById("device-warning-reason");
const policy = {
  minWidth: Number(form.dataset.minWidth), minHeight: Number(form.dataset.minHeight),
  smallScreen: form.dataset.smallScreen, keyboard: form.dataset.keyboard, pointer: form.dataset.pointer,
};
// the form fields the server reads (backend/api/pages.py::DEVICE_FIELDS)
const FIELDS = {
  width: "device_width", height: "device_height", pointer: "device_pointer",
  any_fine_pointer: "device_any_fine_pointer", touch: "device_touch", hover: "device_hover",
};

function warn() {
  const problem = deviceProblem(policy, measureDevice());
  warningReason.textContent = problem || "";
  warning.hidden = !problem;
}

function putMeasurement() {
  const device = measureDevice(); // as the window is when Start is pressed
  for (const [key, name] of Object.entries(FIELDS)) {
    let input = form.querySelector(`input[name="${name}"]`);
    if (!input) {
      input = document.createElement("input");
      input.type = "hidden";
      input.name = name;
      form.append(input);
    }
    input.value = String(device[key]);
  }
}

let sent = false;
form.addEventListener("submit", (event) => {
  if (sent) { event.preventDefault(); return; }
  sent = true;
  putMeasurement();
  button.setAttribute("aria-disabled", "true");
  button.classList.add("is-busy");
  button.textContent = "Starting…";
});
// Coming back with the browser's Back button shows the page from the cache: re-arm it.
window.addEventListener("pageshow", (event) => {
  if (!event.persisted) return;
  sent = false;
  button.removeAttribute("aria-disabled");
  button.classList.remove("is-busy");
  button.textContent = "Start";
  warn();
});
window.addEventListener("resize", warn);
warn();
