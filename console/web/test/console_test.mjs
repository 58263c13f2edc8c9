// The operator console in a real browser (Debian's chromium, headless, driven by
// puppeteer-core) against the real processes on loopback: robot_sim (real time),
// vision_server --source sim://, the console, and then control_client with its observer
// port. What a person at the console would check:
//   * the page loads without errors in its console; the live image arrives;
//   * the overlay's corners are where the vision server put them (within 1 px), for the
//     frame the image shows (the server's own observations read by `inspect echo`);
//   * a click on the marker makes the vision server change its range (its log and reply);
//   * the behaviour on the page follows the run to DONE, the robot's verdict GRASPED;
//   * the 3-D view draws the robot where its pelvis projects;
//   * the modelling flow on the shipped example pair returns its three objects, also with
//     one of them drawn again by hand; a stereo pair captured from two cameras (two vision
//     servers serving the example's left and right images) and modelled with the vision
//     server's own calibration gives the same ball;
//   * the walking plot receives the robot's references and measured ZMP while it walks, and
//     the 3-D view draws the table the behaviour assumes;
//   * a browser that stops reading, or goes away, does not change the vision server's
//     frame rate (within 10 %);
//   * the console also serves https / wss (--tls-cert) with the same page.
// Screenshots go to the folder given (docs/images/ in the docs).
// Usage: node console_test.mjs BUILD_DIR SCREENSHOT_DIR
import { spawn } from "node:child_process";
import fs from "node:fs";
import net from "node:net";
import os from "node:os";
import path from "node:path";
import puppeteer from "puppeteer-core";

const [build, shots] = process.argv.slice(2);
if (!build || !shots) {
  console.error("usage: node console_test.mjs BUILD_DIR SCREENSHOT_DIR");
  process.exit(2);
}
fs.mkdirSync(shots, { recursive: true });
const tmp = fs.mkdtempSync(path.join(os.tmpdir(), "console_test_"));
const procs = [];
let browser = null;

async function fail(msg) {
  console.log("FAIL: " + msg);
  for (const name of fs.readdirSync(tmp).filter((n) => n.endsWith(".log")))
    console.log(`---- ${name}\n` + fs.readFileSync(path.join(tmp, name), "utf8").slice(-2500));
  await cleanup();
  process.exit(1);
}
async function cleanup() {
  if (browser) await browser.close().catch(() => {});
  for (const p of procs) if (p.exitCode === null) p.kill("SIGKILL");
}
process.on("exit", () => { for (const p of procs) if (p.exitCode === null) p.kill("SIGKILL"); });

function start(name, args) {
  const out = fs.openSync(path.join(tmp, name + ".log"), "w");
  const p = spawn(args[0], args.slice(1), { stdio: ["ignore", out, out] });
  procs.push(p);
  return p;
}
const read = (name) => fs.readFileSync(path.join(tmp, name + ".log"), "utf8");
async function waitFor(name, re, timeout_ms = 20000) {
  const end = Date.now() + timeout_ms;
  while (Date.now() < end) {
    const m = read(name).match(re);
    if (m) return m;
    await new Promise((r) => setTimeout(r, 50));
  }
  await fail(`${name}: no ${re} within ${timeout_ms / 1000} s`);
}
function freePort() {
  return new Promise((resolve) => {
    const s = net.createServer().listen(0, "127.0.0.1", () => {
      const p = s.address().port;
      s.close(() => resolve(p));
    });
  });
}
const bin = (p) => path.join(build, p);

const token = "console-test-token-0123456789";
fs.writeFileSync(path.join(tmp, "console.token"), token + "\n", { mode: 0o600 });

start("robot_sim", [bin("sim/robot_sim"), "--port", "0", "--clock", "realtime", "--distance", "1.2", "--bearing-deg", "10",
                    "--seed", "1", "--exit-on-outcome", "--linger", "3", "--time-limit", "150"]);
const simPort = (await waitFor("robot_sim", /listening on [\d.]+:(\d+)/))[1];
const example = path.join(path.dirname(new URL(import.meta.url).pathname), "../../../examples/stereo");
start("vision_server", [bin("vision_server/vision_server"), "--source", `sim://127.0.0.1:${simPort}`, "--port", "0",
                        "--marker-side", "0.05", "--stereo-calibration", path.join(example, "stereo_calibration.yaml")]);
const visionPort = (await waitFor("vision_server", /listening on [\d.]+:(\d+)/))[1];
// The stereo rig's two cameras: vision servers replaying the example's front pair, each
// with its camera's intrinsics from the rig's matrices (examples/stereo/*_camera.yaml).
const rig = {};
for (const side of ["left", "right"]) {
  start(`camera_${side}`, [bin("vision_server/vision_server"), "--source", `images:${path.join(example, `front_${side}.png`)}`,
                           "--loop", "--fps", "5", "--port", "0", "--calib", path.join(example, `${side}_camera.yaml`)]);
  rig[side] = (await waitFor(`camera_${side}`, /listening on [\d.]+:(\d+)/))[1];
}
start("observations", [bin("inspect/inspect"), "--server", `127.0.0.1:${visionPort}`, "echo", "--type", "marker_observation"]);
const observePort = await freePort();
start("console", [bin("console/console"), "--vision", `127.0.0.1:${visionPort}`, "--control", `127.0.0.1:${observePort}`,
                  "--stereo-left", `127.0.0.1:${rig.left}`, "--stereo-right", `127.0.0.1:${rig.right}`,
                  "--console-token-file", path.join(tmp, "console.token"), "--port", "0", "--image-rate-hz", "10"]);
const url = (await waitFor("console", /open (http:\/\/127\.0\.0\.1:\d+\/)/))[1];

browser = await puppeteer.launch({
  executablePath: "/usr/bin/chromium",
  headless: true,
  args: ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--window-size=1360,1100"],
  acceptInsecureCerts: true,  // the https check below uses a test CA of its own
});
const page = await browser.newPage();
await page.setViewport({ width: 1360, height: 1100 });
const pageErrors = [];
page.on("console", (m) => { if (m.type() === "error") pageErrors.push(m.text()); });
page.on("pageerror", (e) => pageErrors.push(String(e)));
page.on("dialog", (d) => d.accept());
await page.goto(url + "#token=" + token);
try {
  await page.waitForFunction(() => window.vgrasp && window.vgrasp.images >= 5 && window.vgrasp.authenticated &&
                             window.vgrasp.camera.overlay && window.vgrasp.camera.overlay.corners_px.length === 4,
                             { timeout: 30000 });
} catch {
  await fail("no image with a FOUND marker on the page within 30 s: " + JSON.stringify(await page.evaluate(() => ({
    images: window.vgrasp?.images, auth: window.vgrasp?.authenticated, overlay: window.vgrasp?.camera?.overlay }))));
}

// The overlay against the server's own observation of the same frame.
function serverObservation(seq) {
  for (const line of read("observations").split("\n")) {
    if (!line.startsWith("{")) continue;
    const o = JSON.parse(line).marker_observation;
    if (o && Number(o.frame_sequence || o.frameSequence) === seq) return o;
  }
  return null;
}
let compared = 0, worst = 0;
for (let k = 0; k < 5; ++k) {
  const ov = await page.evaluate(() => window.vgrasp.camera.overlay);
  if (ov.frame_sequence !== ov.image_frame_sequence || ov.corners_px.length !== 4) continue;
  await new Promise((r) => setTimeout(r, 300));  // let inspect's line reach its file
  const o = serverObservation(ov.frame_sequence);
  if (!o) continue;
  ov.corners_canvas.forEach(([x, y], i) => {
    const c = o.corners[i].position;
    const u = c.u_px ?? c.uPx, v = c.v_px ?? c.vPx;
    worst = Math.max(worst, Math.hypot(x / ov.scale - u, y / ov.scale - v));
  });
  ++compared;
}
if (compared < 3) await fail(`compared the overlay with only ${compared} server observations`);
if (worst > 1.0) await fail(`overlay corners up to ${worst.toFixed(3)} px from the server's`);
console.log(`overlay: ${compared} frames compared with the server's observations, worst corner ${worst.toFixed(4)} px`);

// The operator's click on the marker.
const click = await page.evaluate(() => {
  const ov = window.vgrasp.camera.overlay, c = document.getElementById("camera").getBoundingClientRect();
  const cx = ov.corners_canvas.reduce((a, p) => a + p[0], 0) / 4, cy = ov.corners_canvas.reduce((a, p) => a + p[1], 0) / 4;
  const k = c.width / document.getElementById("camera").width;
  return [c.left + cx * k, c.top + cy * k];
});
await page.mouse.click(click[0], click[1]);
try {
  await page.waitForFunction(() => window.vgrasp.replies.some((r) => r.ok && r.detail.startsWith("target range")), { timeout: 10000 });
} catch {
  await fail("no reply to the click: " + JSON.stringify(await page.evaluate(() => window.vgrasp.replies)));
}
await waitFor("vision_server", /SetTarget pick: target range hue/, 5000);
const range = await page.evaluate(() => document.getElementById("target-range").textContent);
console.log(`click at (${click.map((v) => v.toFixed(0)).join(", ")}): the vision server took it: ${range}`);
await page.screenshot({ path: path.join(shots, "console_live.jpg"), type: "jpeg", quality: 80 });

// The paper's modelling flow: the shipped example pair, one object drawn again by hand
// (the front view's ball: deleted, then a new sphere with its rectangles dragged on both
// images), modelled by the vision server: all three objects, the ball's radius as before.
await page.click("#model-example");
await page.waitForFunction(() => window.vgrasp.modelling.script.objects.length === 6, { timeout: 15000 });
await page.click("#model-run");
await page.waitForFunction(() => window.vgrasp.modelling.result, { timeout: 30000 });
const before = await page.evaluate(() => window.vgrasp.modelling.result.objects);
const radius = (objs) => {
  const ball = objs.find((o) => o.name === "ball" && o.ok);
  return ball && ball.primitives[0].dimensions_m.find((d) => d.name === "radius").value;
};
const r0 = radius(before);
await page.evaluate(() => {
  const m = window.vgrasp.modelling;
  m.selected = m.script.objects.findIndex((o) => o.name === "ball" && o.view === "front");
  m.deleteObject();
  window.vgrasp.modelling.result = null;
});
await page.select("#model-view", "front");
await page.type("#model-name", "ball");
await page.select("#model-type", "sphere");
await page.select("#model-detector", "sobel");
await page.click("#model-new");
async function drag(canvasId, [x, y, w, h], on = page) {
  const at = await on.evaluate((id) => {
    const c = document.getElementById(id), r = c.getBoundingClientRect();
    return { left: r.left, top: r.top, k: (r.width / c.width) * c.scale };
  }, canvasId);
  await on.mouse.move(at.left + x * at.k, at.top + y * at.k);
  await on.mouse.down();
  await on.mouse.move(at.left + (x + w) * at.k, at.top + (y + h) * at.k, { steps: 5 });
  await on.mouse.up();
}
await drag("model-left", [342, 171, 121, 126]);   // around the ball's outline, as the example marks it
await drag("model-right", [385, 157, 107, 113]);
await page.click("#model-run");
await page.waitForFunction(() => window.vgrasp.modelling.result, { timeout: 30000 });
const after = await page.evaluate(() => window.vgrasp.modelling.result.objects);
const names = [...new Set(after.filter((o) => o.ok).map((o) => o.name))].sort();
if (names.join() !== "ball,box,can") await fail(`modelled ${JSON.stringify(after.map((o) => [o.name, o.ok, o.error]))}`);
const r1 = radius(after);
if (!(r0 > 0 && Math.abs(r1 - r0) / r0 < 0.03))
  await fail(`the ball drawn again has radius ${r1 * 1e3} mm, the example's ${r0 * 1e3} mm`);
// The glTF the page saves: binary glTF 2.0 ("glTF" magic, version 2) that the validator passes.
const glb = await page.evaluate(() => window.vgrasp.modelling.result.scene_glb);
const glbPath = path.join(tmp, "scene.glb");
fs.writeFileSync(glbPath, Buffer.from(glb, "base64"));
const magic = fs.readFileSync(glbPath).subarray(0, 8);
if (magic.toString("latin1", 0, 4) !== "glTF" || magic.readUInt32LE(4) !== 2) await fail("the page's glTF is not binary glTF 2.0");
const validated = await new Promise((resolve) => {
  const v = spawn(process.execPath, [path.join(path.dirname(new URL(import.meta.url).pathname), "gltf_validate.mjs"), glbPath],
                  { stdio: ["ignore", "pipe", "inherit"] });
  let out = "";
  v.stdout.on("data", (d) => (out += d));
  v.on("exit", (code) => resolve({ code, out }));
});
if (validated.code !== 0) await fail("glTF-Validator on the page's glTF: " + validated.out);
const drawn3d = await page.evaluate(() => window.vgrasp.view.modelCount);
if (drawn3d < 3) await fail(`${drawn3d} primitives in the 3-D view`);
console.log(`modelling: ${names.join(", ")} from the example pair; the ball drawn again by hand: radius ` +
            `${(r1 * 1e3).toFixed(2)} mm (the example's rectangles: ${(r0 * 1e3).toFixed(2)} mm); ${drawn3d} primitives in 3-D; ` +
            `its glTF valid (${validated.out.trim().split(": ")[1]})`);
await page.evaluate(() => document.getElementById("model-panel").scrollIntoView());
await page.screenshot({ path: path.join(shots, "console_modelling.jpg"), type: "jpeg", quality: 80 });
await page.evaluate(() => window.scrollTo(0, 0));

// A browser that goes away, or one that stops reading, costs the vision server nothing: its
// frame rate (frames captured per second, from the server's own observations) with no
// browser, and with a WebSocket client that connected and never reads (its images wait,
// conflated, in the console). With the real page streaming the rate is printed too: on this
// one 2-core machine the browser's own drawing takes CPU from the simulator's renderer.
function rate(fromMs, toMs) {
  let n = 0;
  for (const line of read("observations").split("\n")) {
    if (!line.startsWith("{")) continue;
    const o = JSON.parse(line).marker_observation;
    const t = Number(o.capture_time_ns || o.captureTimeNs) / 1e6;
    if (t >= fromMs && t < toMs) ++n;
  }
  return n / ((toMs - fromMs) / 1000);
}
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
let t0 = Date.now();
await sleep(3000);
const withBrowser = rate(t0, Date.now());
await page.close();
await sleep(500);
t0 = Date.now();
await sleep(3000);
const without = rate(t0, Date.now());
const stalled = net.connect(Number(new URL(url).port), "127.0.0.1");
stalled.on("error", () => {});
stalled.write("GET /ws HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n" +
              "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n");
stalled.pause();  // and never read again
await sleep(1500);
t0 = Date.now();
await sleep(3000);
const withStalled = rate(t0, Date.now());
stalled.destroy();
if (!(withStalled > 0.9 * without && without > 20))
  await fail(`frame rate ${withStalled.toFixed(1)} Hz with a stalled browser, ${without.toFixed(1)} Hz with none`);
console.log(`vision server: ${without.toFixed(1)} frames/s with no browser, ${withStalled.toFixed(1)} with one that never ` +
            `reads, ${withBrowser.toFixed(1)} with the page streaming images on this machine`);
const page2 = await browser.newPage();
await page2.setViewport({ width: 1360, height: 1100 });
page2.on("console", (m) => { if (m.type() === "error") pageErrors.push(m.text()); });
page2.on("pageerror", (e) => pageErrors.push(String(e)));
page2.on("dialog", (d) => d.accept());
await page2.goto(url + "#token=" + token);
await page2.waitForFunction(() => window.vgrasp && window.vgrasp.images >= 2, { timeout: 30000 });

// A stereo pair from the rig's cameras, on a fresh page: captured, the ball marked on it,
// modelled with the vision server's own calibration (the page's script names none).
await page2.waitForFunction(() => window.vgrasp.links && window.vgrasp.links.stereo && window.vgrasp.links.stereo.every(Boolean),
                            { timeout: 15000 }).catch(() => fail("the stereo cameras never linked"));
await page2.click("#model-capture");
try {
  // The pair's images come before the console's reply that ends the capture: wait for both.
  await page2.waitForFunction(() => window.vgrasp.modelling.script.views.some((v) => v.name === "capture1") &&
                                    window.vgrasp.replies.some((r) => r.ok && (r.detail || "").startsWith("stereo pair")),
                              { timeout: 15000 });
} catch {
  await fail("no stereo capture: " + JSON.stringify(await page2.evaluate(() => window.vgrasp.replies.slice(-3))));
}
const captureReply = await page2.evaluate(() => window.vgrasp.replies.find((r) => r.detail.startsWith("stereo pair")).detail);
await page2.evaluate(() => { document.getElementById("model-name").value = "ball"; });
await page2.select("#model-view", "capture1");
await page2.select("#model-type", "sphere");
await page2.select("#model-detector", "sobel");
await page2.click("#model-new");
await page2.evaluate(() => document.getElementById("model-panel").scrollIntoView());
await drag("model-left", [342, 171, 121, 126], page2);
await drag("model-right", [385, 157, 107, 113], page2);
await page2.click("#model-run");
await page2.waitForFunction(() => window.vgrasp.modelling.result, { timeout: 30000 })
  .catch(async () => fail("no model of the captured pair: " + JSON.stringify(await page2.evaluate(() => ({
    status: document.getElementById("model-status").textContent, replies: window.vgrasp.replies.slice(-3),
    script: window.vgrasp.modelling.yaml() })))));
const captured = await page2.evaluate(() => window.vgrasp.modelling.result.objects);
const rc = radius(captured);
if (!(rc > 0 && Math.abs(rc - r0) / r0 < 0.03))
  await fail(`the ball on the captured pair: ${JSON.stringify(captured.map((o) => [o.name, o.ok, o.error]))}, radius ${rc}`);
console.log(`stereo capture: ${captureReply}; the ball on it: radius ${(rc * 1e3).toFixed(2)} mm ` +
            `(the example's files: ${(r0 * 1e3).toFixed(2)} mm), modelled with the server's calibration`);
await page2.evaluate(() => window.scrollTo(0, 0));

// The run, watched from the page.
start("control_client", [bin("control_client/control_client"), "--server", `127.0.0.1:${visionPort}`, "--robot",
                         `sim://127.0.0.1:${simPort}`, "--observe-port", String(observePort), "--robot-name", "suralp",
                         "--exit-when-done", "--quiet-observations"]);
await page2.evaluate(() => {
  window.vgrasp.statesSeen = [];
  setInterval(() => {
    const s = window.vgrasp.lastStatus && window.vgrasp.lastStatus.state;
    const seen = window.vgrasp.statesSeen;
    if (s && seen[seen.length - 1] !== s) seen.push(s);
  }, 50);
});
// The walking plot, 4 s into the approach: the robot's references and its measured ZMP
// arrive while it walks (the control client's samples, every control tick, through the
// console), and are drawn.
async function checkWalkingPlot() {
  const walking = await page2.evaluate(() => {
  const p = window.vgrasp.walkPlot, s = p.samples;
  const c = document.getElementById("walkplot"), px = c.getContext("2d").getImageData(0, 0, c.width, c.height).data;
  let orange = 0;  // the ZMP reference's colour, #ef6c00
  for (let i = 0; i < px.length; i += 4) if (Math.abs(px[i] - 0xef) < 8 && Math.abs(px[i + 1] - 0x6c) < 8 && px[i + 2] < 12) ++orange;
  const ys = s.filter((x) => x.p_W_zmp_ref).map((x) => x.p_W_zmp_ref[1]);
  return { received: p.received, measured: s.filter((x) => x.p_W_zmp_measured).length, kept: s.length, orange,
           ySpan: ys.length ? Math.max(...ys) - Math.min(...ys) : 0 };
});
  if (!(walking.received > 100 && walking.measured > 0 && walking.orange > 50 && walking.ySpan > 0.1))
    await fail("the walking plot: " + JSON.stringify(walking));
  console.log(`walking plot: ${walking.received} samples received (${walking.kept} in the window, ${walking.measured} with a ` +
            `measured ZMP); the ZMP reference sways ${(walking.ySpan * 100).toFixed(1)} cm across the window`);
  await page2.evaluate(() => document.getElementById("walk-panel").scrollIntoView());
  await page2.screenshot({ path: path.join(shots, "console_walking_plot.jpg"), type: "jpeg", quality: 80 });
  await page2.evaluate(() => window.scrollTo(0, 0));
}
let approachShot = false;
const runEnd = Date.now() + 180000;
for (;;) {
  const s = await page2.evaluate(() => window.vgrasp.lastStatus && window.vgrasp.lastStatus.state);
  if (s === "APPROACH" && !approachShot) {
    await new Promise((r) => setTimeout(r, 4000));
    await page2.screenshot({ path: path.join(shots, "console_walking.jpg"), type: "jpeg", quality: 80 });
    await checkWalkingPlot();
    approachShot = true;
  }
  if (s && ["DONE", "UNREACHABLE", "LOST", "FAILED", "ABORTED"].includes(s)) break;
  if (Date.now() > runEnd) await fail(`the page's behaviour never ended (last ${s})`);
  await new Promise((r) => setTimeout(r, 200));
}
await page2.waitForFunction(() => window.vgrasp.statesSeen[window.vgrasp.statesSeen.length - 1] === window.vgrasp.lastStatus.state,
                            { timeout: 2000 }).catch(() => {});
const seen = await page2.evaluate(() => window.vgrasp.statesSeen);
const final = seen[seen.length - 1];
if (final !== "DONE") await fail(`the run ended in ${final} (${seen.join(" -> ")})`);
if (!approachShot) await fail("the run never walked (no APPROACH seen while polling)");
for (const s of ["TRACK", "APPROACH", "REACH", "DONE"])
  if (!seen.includes(s)) await fail(`the page never showed ${s}: ${seen.join(" -> ")}`);
await waitFor("control_client", /OUTCOME_GRASPED/, 10000);
console.log(`behaviour on the page: ${seen.join(" -> ")}; the simulator judged GRASPED`);

const table = await page2.evaluate(() => window.vgrasp.lastStatus.table && window.vgrasp.view.table.visible &&
                                          window.vgrasp.lastStatus.table.top_height_m);
if (!(table > 0.5 && table < 1.0)) await fail(`the 3-D view's table: top at ${table}`);
console.log(`3-D view: the table the behaviour assumes, its top at ${table.toFixed(3)} m`);

// The 3-D view: the pelvis's projection is drawn (not the background colour).
const where = await page2.evaluate(() => {
  const p = window.vgrasp.view.pelvisOnScreen(), r = window.vgrasp.view.renderer.domElement.getBoundingClientRect();
  return p && [r.left + p[0], r.top + p[1]];
});
if (!where) await fail("the 3-D view has no robot");
const clip = await page2.screenshot({ clip: { x: Math.round(where[0]) - 2, y: Math.round(where[1]) - 2, width: 5, height: 5 },
                                     encoding: "base64" });
const bg = await page2.screenshot({ clip: { x: Math.round(where[0]) - 2, y: Math.round(where[1]) + 120, width: 5, height: 5 },
                                   encoding: "base64" });
if (clip === bg) await fail("the 3-D view shows the same pixels at the pelvis as on the floor below it");
await page2.screenshot({ path: path.join(shots, "console_done.jpg"), type: "jpeg", quality: 80 });
if (pageErrors.length) await fail("errors in the page's console: " + pageErrors.join("; "));

// The same page over https and wss, from a console with a certificate (scripts/make-certs).
const pki = path.join(tmp, "pki");
await new Promise((resolve) => spawn(path.join(path.dirname(new URL(import.meta.url).pathname), "../../../scripts/make-certs"),
                                     [pki, "127.0.0.1"], { stdio: "ignore" }).on("exit", resolve));
start("console_tls", [bin("console/console"), "--vision", `127.0.0.1:${visionPort}`, "--port", "0",
                      "--tls-cert", path.join(pki, "server.pem"), "--tls-key", path.join(pki, "server.key"),
                      "--console-token-file", path.join(tmp, "console.token")]);
const tlsUrl = (await waitFor("console_tls", /open (https:\/\/127\.0\.0\.1:\d+\/)/))[1];
const page3 = await browser.newPage();
page3.on("pageerror", (e) => pageErrors.push(String(e)));
await page3.goto(tlsUrl + "#token=" + token);
try {
  await page3.waitForFunction(() => window.vgrasp && window.vgrasp.authenticated && window.vgrasp.links && window.vgrasp.links.vision,
                              { timeout: 15000 });
} catch {
  await fail("the https page did not connect over wss: " + JSON.stringify(await page3.evaluate(() => window.vgrasp?.links)));
}
console.log(`https: ${tlsUrl} served the page, wss authenticated, the vision server linked`);
if (pageErrors.length) await fail("errors in the page's console: " + pageErrors.join("; "));
console.log("PASS");
await cleanup();
