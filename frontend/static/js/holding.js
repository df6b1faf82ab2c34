// The holding page: send the same start form again after the wait the server asked for.
// Without JavaScript the "Try again now" button does the same by hand.
const form = document.getElementById("holding-form");
const status = document.getElementById("holding-status");
const wait = Math.max(5, Number(form.dataset.retryAfter) || 15);
let left = wait;
const tick = () => {
  left -= 1;
  if (left <= 0) {
    status.textContent = "Trying again…";
    form.submit();
    return;
  }
  status.textContent = `Waiting for a place… trying again in ${left} s`;
  window.setTimeout(tick, 1000);
};
window.setTimeout(tick, 1000);
