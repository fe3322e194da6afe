// Headless Chromium (Debian's, driven by playwright-core) opens the page of `sextant view`
// while sextantd replays the desk scene: the page, a client of the same Foxglove WebSocket
// server, must count growing poses, show the state and the map, and draw it (a screenshot is
// saved in the build tree: view.png).
import fs from "node:fs";
import path from "node:path";
import { chromium } from "playwright-core";
import { args, check, main, sleep, startDaemon, startView, freePort, waitFor } from "./harness.mjs";

await main(async () => {
  const port = await freePort();
  // No --map: the daemon's own map comes over DDS (rt/<camera>/map_points).
  await startView(port, []);
  startDaemon();

  const browser = await chromium.launch({
    executablePath: "/usr/bin/chromium",
    args: ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
           "--disable-background-networking", "--disable-component-update", "--disable-sync",
           "--use-gl=swiftshader", "--enable-unsafe-swiftshader"],
  });
  try {
    const page = await browser.newPage({ viewport: { width: 1280, height: 720 } });
    const errors = [];
    page.on("pageerror", (error) => errors.push(error.message));
    page.on("console", (m) => { if (m.type() === "error") errors.push(m.text()); });
    await page.goto(`http://127.0.0.1:${port}/`);
    check(await page.title() === "sextant view", "the page loads");

    const state = () => page.evaluate(() => ({ ...window.sextantView, lastPose: undefined }));
    await waitFor(async () => (await state()).posesReceived > 0, 90000, "the page's first pose");
    const first = (await state()).posesReceived;
    const start = Date.now();
    // Ends as soon as it holds (~1 s in release); a sanitizer build of sextantd is ~50x slower.
    await waitFor(async () => (await state()).posesReceived > first + 20, 90000,
                  `the page's pose count to grow from ${first}`);
    const later = await state();
    check(later.posesReceived > first + 20,
          `the page's pose count grows (${first} then ${later.posesReceived} ` +
              `${((Date.now() - start) / 1000).toFixed(1)} s later)`);
    check(later.connected, "the page is connected");
    check(later.mapPoints > 100, `the page has the map's ${later.mapPoints} points`);
    check(later.cameras.includes("desk"), "the page knows the camera desk");
    const shown = Number(await page.textContent("#poses-received"));
    check(shown >= first, `the page shows the count (${shown})`);
    check(["ok", "weak", "lost"].includes(await page.textContent("#state")),
          `the page shows the state (${await page.textContent("#state")})`);
    check(/\d+ of \d+ matches/.test(await page.textContent("#inliers")), "the page shows inliers");
    await waitFor(async () => /fps/.test(await page.textContent("#daemon")), 10000, "the status");
    check(later.webgl, "WebGL runs (swiftshader)");
    check(errors.length === 0, `no script errors (${errors.join(" | ")})`);

    // Let the trajectory grow a little for the picture.
    await sleep(2000);
    fs.mkdirSync(args.outDir, { recursive: true });
    const screenshot = path.join(args.outDir, "view.png");
    await page.screenshot({ path: screenshot });
    check(fs.statSync(screenshot).size > 10000, `screenshot saved: ${screenshot}`);

    // The panel fits common windows whole: nothing of it is cut off or covered by the scene,
    // and nothing inside it is wider than it (a 1400 x 900 window once cut its left edge).
    for (const [width, height] of [[1280, 720], [1400, 900], [1920, 1080], [1024, 600]]) {
      await page.setViewportSize({ width, height });
      await sleep(300);  // the scene's resize handler and a frame
      const fit = await page.evaluate(() => {
        const aside = document.querySelector("aside").getBoundingClientRect();
        const scene = document.querySelector("#scene").getBoundingClientRect();
        const shown = [...document.querySelectorAll("aside *")]
            .map((e) => e.getBoundingClientRect()).filter((r) => r.width > 0 && r.height > 0);
        const widest = Math.max(...shown.map((r) => r.right));
        const leftmost = Math.min(...shown.map((r) => r.left));
        const panel = document.querySelector("aside");
        const padding = parseFloat(getComputedStyle(panel).paddingRight);
        return { aside: { left: aside.left, right: aside.right, width: aside.width,
                          contentRight: aside.left + panel.clientLeft + panel.clientWidth - padding },
                 sceneRight: scene.right, widest, leftmost, innerWidth: window.innerWidth,
                 overflowX: panel.scrollWidth - panel.clientWidth,
                 charts: [latencyChart.layout, fpsChart.layout] };
      });
      const what = `${width}x${height}: ${JSON.stringify(fit)}`;
      check(fit.aside.right <= fit.innerWidth + 0.5 && fit.aside.width >= 380,
            `the panel is inside the window (${what})`);
      check(fit.sceneRight <= fit.aside.left + 0.5, `the scene ends where the panel begins (${what})`);
      check(fit.leftmost >= fit.aside.left && fit.widest <= fit.aside.contentRight + 0.5 &&
                fit.overflowX <= 0, `nothing in the panel is cut off (${what})`);
      check(fit.charts.every((c) => c.legendLeft >= (c.legendRow ? 0 : c.titleRight)),
            `the charts' legends clear their titles (${what})`);
      const shot = path.join(args.outDir, `view-${width}x${height}.png`);
      await page.screenshot({ path: shot });
      check(fs.statSync(shot).size > 10000, `screenshot saved: ${shot}`);
    }
  } finally {
    await browser.close();
  }
});
