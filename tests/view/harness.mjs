// What the view's Node tests share: their arguments, free ports, and the processes they run
// (sextant view, and sextantd replaying the daemon tests' desk scene on a private DDS domain).
//   node TEST.mjs SEXTANT SEXTANTD SCENE_DIR SOURCE_DIR OUT_DIR DOMAIN
import { spawn } from "node:child_process";
import fs from "node:fs";
import net from "node:net";
import os from "node:os";
import path from "node:path";

const [sextant, sextantd, sceneDir, sourceDir, outDir, domainText] = process.argv.slice(2);
export const args = { sextant, sextantd, sceneDir, sourceDir, outDir, domain: Number(domainText) };
export const profiles = path.join(sourceDir, "config/dds/sextant-loopback.xml");
export const camera = "desk";

export function fail(message) {
  console.error(`FAIL: ${message}`);
  process.exitCode = 1;
  throw new Error(message);
}

export function check(condition, message) {
  if (!condition) fail(message);
  console.log(`ok: ${message}`);
}

export const sleep = (ms) => new Promise((resolve) => setTimeout(resolve, ms));

export async function waitFor(condition, timeoutMs, what) {
  const deadline = Date.now() + timeoutMs;
  for (;;) {
    const value = await condition();
    if (value) return value;
    if (Date.now() > deadline) fail(`timed out after ${timeoutMs} ms waiting for ${what}`);
    await sleep(100);
  }
}

// A port the kernel just gave out and took back (for the view to listen on).
export function freePort() {
  return new Promise((resolve, reject) => {
    const server = net.createServer();
    server.on("error", reject);
    server.listen(0, "127.0.0.1", () => {
      const { port } = server.address();
      server.close(() => resolve(port));
    });
  });
}

const children = [];

// Runs a program, keeping its output (printed if the test fails).
export function run(name, program, argv) {
  const child = spawn(program, argv, { stdio: ["ignore", "pipe", "pipe"] });
  child.output = "";
  child.stdout.on("data", (d) => (child.output += d));
  child.stderr.on("data", (d) => (child.output += d));
  child.exited = new Promise((resolve) => child.on("exit", (code, signal) => resolve({ code, signal })));
  child.label = name;
  children.push(child);
  return child;
}

export async function startView(port, extra = []) {
  const view = run("sextant view", sextant, [
    "view", "--domain", String(args.domain), "--port", String(port), "--camera", camera,
    "--profiles", profiles, ...extra,
  ]);
  await waitFor(
    async () => view.output.includes("sextant view: http://") || view.exitCode !== null,
    20000, "sextant view to listen");
  if (view.exitCode !== null) fail(`sextant view exited: ${view.output}`);
  return view;
}

// sextantd replaying the scene's 2 s video in a loop at 30 fps, once the view's reader matched.
export function startDaemon() {
  const scratch = fs.mkdtempSync(path.join(os.tmpdir(), "sextant-view-test-"));
  const config = path.join(scratch, "sextant.yaml");
  fs.writeFileSync(config, [
    `camera_name: ${camera}`,
    `map: ${path.join(sceneDir, "desk.smap")}`,
    "source:",
    "  type: replay",
    "  replay:",
    `    path: ${path.join(sceneDir, "desk/video/rgb.txt")}`,
    "    pacing: fixed",
    "    fps: 30",
    "    loop: true",
    "dds:",
    `  domain: ${args.domain}`,
    `  profiles: ${profiles}`,
    "  wait_for_readers: 1",
    "status:",
    "  period_ms: 200",
    "",
  ].join("\n"));
  return run("sextantd", sextantd, ["--config", config]);
}

// Stops every process started here (SIGTERM, then SIGKILL), printing their output on failure.
export async function stopAll() {
  for (const child of children) {
    if (child.exitCode === null && child.signalCode === null) {
      child.kill("SIGTERM");
      const timer = setTimeout(() => child.kill("SIGKILL"), 10000);
      await child.exited;
      clearTimeout(timer);
    }
    if (process.exitCode) console.error(`---- ${child.label} ----\n${child.output}`);
  }
}

// Runs the test body, always stopping the processes; exit code 1 on any failure.
export async function main(body) {
  try {
    await body();
  } catch (error) {
    process.exitCode = 1;
    console.error(error);
  } finally {
    await stopAll();
  }
  process.exit(process.exitCode ?? 0);
}
