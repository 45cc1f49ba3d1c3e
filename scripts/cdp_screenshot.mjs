// Saves a screenshot of the first page of a Chromium started with --remote-debugging-port,
// after waiting in real time for the page to draw (the Rerun web viewer compiles its wasm and
// streams the recording in the background, which Chromium's virtual time does not wait for).
//
//   node --experimental-websocket scripts/cdp_screenshot.mjs PORT OUT.png WAIT_MS
import { writeFileSync } from "node:fs";

const [port, out, waitMs] = process.argv.slice(2);
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

async function pageSocket() {
  for (let i = 0; i < 60; i++) {
    try {
      const targets = await (await fetch(`http://127.0.0.1:${port}/json`)).json();
      const page = targets.find((t) => t.type === "page");
      if (page) return page.webSocketDebuggerUrl;
    } catch {}
    await sleep(500);
  }
  throw new Error(`no page on the DevTools port ${port}`);
}

const ws = new WebSocket(await pageSocket());
await new Promise((r, e) => { ws.onopen = r; ws.onerror = e; });
let id = 0;
const pending = new Map();
ws.onmessage = (m) => {
  const msg = JSON.parse(m.data);
  if (pending.has(msg.id)) { pending.get(msg.id)(msg); pending.delete(msg.id); }
};
const call = (method, params = {}) =>
  new Promise((r) => { pending.set(++id, r); ws.send(JSON.stringify({ id, method, params })); });

await sleep(Number(waitMs));
const shot = await call("Page.captureScreenshot", { format: "png" });
if (!shot.result) throw new Error(`screenshot failed: ${JSON.stringify(shot.error)}`);
writeFileSync(out, Buffer.from(shot.result.data, "base64"));
ws.close();
