// A page the browser restores from its back/forward cache would show an old step: ask the
// server again, which always answers with the participant's current step.
window.addEventListener("pageshow", (event) => {
  if (event.persisted) window.location.reload();
});

const copy = document.getElementById("copy-resume");
const link = document.getElementById("resume-link");
const status = document.getElementById("resume-status");
if (copy && link) {
  copy.addEventListener("click", async () => {
    try {
      await navigator.clipboard.writeText(link.href);
      status.textContent = "Copied. Open this link to come back to where you are.";
    } catch {
      status.textContent = "Copying did not work here: select the link and copy it.";
    }
  });
}
