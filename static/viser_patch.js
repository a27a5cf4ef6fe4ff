// yanksim's additions to viser's client page. app.gui.viewer serves viser's own index.html on
// the viewer's port with this file inlined at the end of <head>; nothing else changes.
(() => {
  "use strict";
  // 1. Enter in a form's text box applies what the box shows. viser sends a box's value
  //    through one 50 ms throttled sender which the form's submit shares: a submit right
  //    after fast typing replaced the last keystrokes' update in that sender, so the
  //    server applied what it had heard last ("7.25" ran as 7). Enter is held until the
  //    sender has sent the final text (it does within one throttle period of the last
  //    keystroke; timers fire in deadline order), then the form is submitted.
  const HOLD_MS = 150;
  let lastInput = 0;
  document.addEventListener("input", () => { lastInput = performance.now(); }, true);
  document.addEventListener("keydown", (e) => {
    const el = e.target;
    if (e.key !== "Enter" || e.isComposing || !(el instanceof HTMLInputElement) || !el.form) return;
    e.preventDefault();
    e.stopPropagation();
    const form = el.form;
    const fire = () => {
      const wait = lastInput + HOLD_MS - performance.now();
      if (wait > 0) { setTimeout(fire, wait); return; }
      form.requestSubmit();
    };
    setTimeout(fire, HOLD_MS);
  }, true);

  // 2. A log slider's own number box shows log10 of the value ("-3.3" beside
  //    "beta = 5.0e-4"): hidden; the label says the value and the text field below
  //    takes exact values. Log sliders are the ones labelled "<name> = <m.m>e<x> <unit>".
  const LOG_LABEL = /^[\w ,]+ = -?\d\.\de-?\d+( .*)?$/;
  function hideLogBoxes() {
    for (const label of document.querySelectorAll("label")) {
      if (!LOG_LABEL.test(label.textContent.trim())) continue;
      const row = label.closest(".mantine-Flex-root");
      const box = row && row.querySelector(".mantine-NumberInput-root");
      if (box && box.style.display !== "none") box.style.display = "none";
    }
  }
  let queued = false;
  new MutationObserver(() => {
    if (queued) return;
    queued = true;
    setTimeout(() => { queued = false; hideLogBoxes(); }, 50);
  }).observe(document.documentElement, {childList: true, subtree: true, characterData: true});

  // 3. Tell the embedding page (static/index.html) what the viewer is doing: connected
  //    to the server, then its panel and scene are there (the page hides its overlay).
  if (window.parent !== window) {
    let said = "";
    const tell = setInterval(() => {
      const m = window.__viserMutable;
      const ready = !!(m && m.nodeRefFromName && m.nodeRefFromName["/master/handle"] &&
                       document.querySelector("label"));
      const what = ready ? "yanksim-viewer-ready" : (m && m.sendMessage ? "yanksim-viewer-connecting" : "");
      if (what && what !== said) { said = what; window.parent.postMessage(what, "*"); }
      if (ready) clearInterval(tell);
    }, 250);
  }
})();
