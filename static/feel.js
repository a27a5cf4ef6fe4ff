// yanksim: hear and feel the contact, and drive the master from a gamepad.
//
// Talks to the server over its feel websocket (/ws/feel, app/feel.py): the server sends
// the contact force, its impacts (with their peak yank) and the ringing frequency at
// ~60 Hz; the page sends the gamepad's hand target at its frame rate. Everything is
// feature-detected: no gamepad, no vibration actuator or no WebAudio leaves the page
// working and says so in the Feel panel. Sound is off until the user turns it on (a
// browser only starts audio from a user gesture).
(() => {
  "use strict";
  const SPAN_M = 0.08;                 // full stick (or trigger) travel moves the hand this far [m]
                                       // (a scenario's contact is within it from the start)
  const YANK_QUIET = 10, YANK_FULL = 1e3;  // N/s: the click's loudness goes with log10(yank)
                                           // between these (a hammer blow on the nail: ~200 N/s)
  const DEAD_ZONE = 0.15;              // stick or trigger travel that means "the user moved it"
  const state = {
    ws: null, sound: false, volume: 0.5, pad: true, padInput: "stick", fullScaleN: 50,
    audio: null, hum: null, humGain: null, padActive: false, padIdleSince: 0, grabX: 0,
    latencies: [], transits: [], rumbles: [], last: null, status: {}, spanM: SPAN_M,
  };
  window.__feel = state;  // for tests and the curious

  // -- the panel ---------------------------------------------------------------------
  function panel() {
    const box = document.createElement("details");
    box.id = "feel";
    box.innerHTML = `
      <summary title="sound and gamepad">Feel</summary>
      <div class="feel-body">
        <label><input type="checkbox" id="feel-sound"> Sound of the contact</label>
        <label>Volume <input type="range" id="feel-volume" min="0" max="1" step="0.05" value="0.5"></label>
        <label><input type="checkbox" id="feel-pad" checked> Gamepad drives the hand</label>
        <label>Input <select id="feel-input"><option value="stick">left stick</option>
          <option value="trigger">right trigger</option></select></label>
        <label>Rumble full scale <input type="number" id="feel-full" min="1" max="1000" step="1" value="50"> N</label>
        <div id="feel-status" aria-live="polite"></div>
        <div id="feel-latency"></div>
      </div>`;
    const style = document.createElement("style");
    style.textContent = `
      #feel { position: relative; font-size: 12px; }
      #feel summary { cursor: pointer; color: #8cc8ff; }
      #feel .feel-body { position: absolute; right: 0; top: 22px; z-index: 10; background: #1d2733;
        border: 1px solid #34495e; padding: 8px 10px; width: 260px; display: grid; gap: 6px; }
      #feel-status, #feel-latency { color: #aab; }`;
    document.head.appendChild(style);
    (document.querySelector("header") || document.body).appendChild(box);
    const $ = (id) => document.getElementById(id);
    $("feel-sound").addEventListener("change", (e) => setSound(e.target.checked));
    $("feel-volume").addEventListener("input", (e) => { state.volume = +e.target.value; });
    $("feel-pad").addEventListener("change", (e) => { state.pad = e.target.checked; if (!state.pad) release(); });
    $("feel-input").addEventListener("change", (e) => { state.padInput = e.target.value; });
    $("feel-full").addEventListener("change", (e) => {
      const v = Number(e.target.value);
      if (Number.isFinite(v) && v >= 1 && v <= 1000) state.fullScaleN = v;
      else { e.target.value = state.fullScaleN; say("rumble", `full scale ${e.target.value}: must be 1-1000 N`); }
    });
  }

  function say(what, text) {
    state.status[what] = text;
    const el = document.getElementById("feel-status");
    if (el) el.textContent = Object.values(state.status).filter(Boolean).join(" · ");
  }

  // -- sound -------------------------------------------------------------------------
  function setSound(on) {
    const Ctx = window.AudioContext || window.webkitAudioContext;
    if (on && !Ctx) { say("audio", "no audio in this browser"); document.getElementById("feel-sound").checked = false; return; }
    state.sound = on;
    if (on && !state.audio) {
      state.audio = new Ctx();
      state.humGain = state.audio.createGain();
      state.humGain.gain.value = 0;
      state.humGain.connect(state.audio.destination);
      state.hum = state.audio.createOscillator();
      state.hum.type = "triangle";
      state.hum.frequency.value = 110;
      state.hum.connect(state.humGain);
      state.hum.start();
    }
    if (state.audio) (on ? state.audio.resume() : state.audio.suspend()).catch(() => {});
    say("audio", on ? "" : "sound off");
  }

  function click(impact) {
    const ctx = state.audio;
    const n = Math.max(1, Math.round(ctx.sampleRate * 0.012));
    const buf = ctx.createBuffer(1, n, ctx.sampleRate);
    const d = buf.getChannelData(0);
    for (let i = 0; i < n; i++) d[i] = (Math.random() * 2 - 1) * Math.exp(-i / (n / 5));
    const src = ctx.createBufferSource();
    src.buffer = buf;
    const g = ctx.createGain();
    const level = Math.log10(Math.max(impact.yank_peak, YANK_QUIET) / YANK_QUIET) / Math.log10(YANK_FULL / YANK_QUIET);
    g.gain.value = state.volume * Math.min(1, Math.max(0.05, level));
    src.connect(g).connect(ctx.destination);
    src.start();
    // from the instant the simulation reached the contact to the instant the click leaves
    // the speakers: now, plus what the audio stack adds before output
    const outMs = 1e3 * ((ctx.baseLatency || 0) + (ctx.outputLatency || 0));
    const latency = performance.timeOrigin + performance.now() + outMs - impact.wall_ms;
    state.latencies.push(latency);
    if (state.latencies.length > 200) state.latencies.shift();
    const s = [...state.latencies].sort((a, b) => a - b);
    document.getElementById("feel-latency").textContent =
      `contact to sound: median ${s[s.length >> 1].toFixed(0)} ms, worst ${s[s.length - 1].toFixed(0)} ms`;
  }

  function audibleHz(hz) {
    // the ringing of a contact is often below hearing: transpose it up by octaves, which
    // keeps the ratio between P's and PD's ringing (what the ear compares)
    if (!(hz > 0)) return 0;
    let f = hz;
    while (f < 110) f *= 2;
    return Math.min(f, 2000);
  }

  function sound(msg) {
    if (!state.sound || !state.audio) return;
    for (const imp of msg.impacts) click(imp);
    const now = state.audio.currentTime;
    const loud = msg.contact ? state.volume * 0.3 * Math.min(1, msg.f / state.fullScaleN) : 0;
    state.humGain.gain.setTargetAtTime(loud, now, 0.01);
    const f = audibleHz(msg.hum_hz);
    if (f > 0) state.hum.frequency.setTargetAtTime(f, now, 0.02);
  }

  // -- gamepad -------------------------------------------------------------------------
  function pads() {
    if (!navigator.getGamepads) return [];
    return Array.from(navigator.getGamepads() || []).filter(Boolean);
  }

  function rumble(msg) {
    if (!state.pad) return;
    const pad = pads()[0];
    if (!pad) return;
    const act = pad.vibrationActuator;
    if (!act || !act.playEffect) { say("rumble", "this gamepad has no vibration actuator"); return; }
    const f = Math.max(msg.f_max, ...msg.impacts.map((i) => i.f_peak));
    if (!(f > 0)) return;  // free motion: nothing to feel
    const mag = Math.min(1, f / state.fullScaleN);
    const effects = act.effects || ["dual-rumble"];
    const trigger = state.padInput === "trigger" && effects.includes("trigger-rumble");
    const params = trigger
      ? { duration: 40, startDelay: 0, leftTrigger: 0, rightTrigger: mag, strongMagnitude: 0, weakMagnitude: 0 }
      : { duration: 40, startDelay: 0, strongMagnitude: mag, weakMagnitude: 0.5 * mag };
    state.rumbles.push({ effect: trigger ? "trigger-rumble" : "dual-rumble", magnitude: mag, f });
    if (state.rumbles.length > 500) state.rumbles.shift();
    act.playEffect(trigger ? "trigger-rumble" : "dual-rumble", params).catch(() => {});
  }

  function release() {  // the hand stays where the stick left it, as after a mouse drag
    state.padActive = false;
  }

  function padFrame() {
    requestAnimationFrame(padFrame);
    const pad = state.pad ? pads()[0] : null;
    if (!pad) {
      say("pad", navigator.getGamepads ? (state.pad ? "no gamepad connected" : "") : "no gamepad API");
      release();
      return;
    }
    say("pad", `gamepad: ${pad.id || "connected"}`);
    let u;  // -1..1 (stick, +: towards the slave's side, +x) or 0..1 (trigger)
    if (state.padInput === "trigger") {
      const b = pad.buttons[7];
      u = b ? (typeof b === "object" ? b.value : b) : 0;
    } else {
      u = pad.axes[0] || 0;
    }
    const moved = state.padInput === "trigger" ? u > DEAD_ZONE / 2 : Math.abs(u) > DEAD_ZONE;
    const now = performance.now();
    if (moved && !state.padActive && state.last) state.grabX = state.last.x_m;  // take over where it is
    if (moved) { state.padActive = true; state.padIdleSince = now; }
    else if (state.padActive && now - state.padIdleSince > 1000) { release(); return; }
    if (state.padActive && state.last) {
      const [lo, hi] = state.last.rail;
      send({ target_m: Math.min(hi, Math.max(lo, state.grabX + u * SPAN_M)) });
    }
  }

  // -- the websocket -------------------------------------------------------------------
  function send(obj) {
    if (state.ws && state.ws.readyState === 1) state.ws.send(JSON.stringify(obj));
  }

  function connect() {
    const ws = new WebSocket(`${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/ws/feel`);
    state.ws = ws;
    ws.onmessage = (e) => {
      const msg = JSON.parse(e.data);
      if (msg.error) { say("server", msg.error); return; }
      state.last = msg;
      // the message's own way from the server's clock to this page's handler (part of the latency)
      state.transits.push(performance.timeOrigin + performance.now() - msg.wall_ms);
      if (state.transits.length > 600) state.transits.shift();
      sound(msg);
      rumble(msg);
    };
    ws.onopen = () => say("server", "");
    ws.onclose = () => { say("server", "feel feed reconnecting"); setTimeout(connect, 1000); };
  }

  function start() {
    panel();
    say("audio", (window.AudioContext || window.webkitAudioContext) ? "sound off" : "no audio in this browser");
    connect();
    requestAnimationFrame(padFrame);
  }
  if (document.readyState === "loading") document.addEventListener("DOMContentLoaded", start);
  else start();
})();
