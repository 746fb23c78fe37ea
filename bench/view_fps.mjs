// Frames per second of `regroup view`'s page in headless Chromium (Debian's, /usr/bin/chromium),
// driven by Playwright (playwright-core, npm). Not part of the tests.
//
//   cd bench && npm install --no-save playwright-core@1.64.1 && node view_fps.mjs FLIGHT.html [SECONDS]
//
// Opens the page, calls window.regroupPlayer.play() at 1x, and after SECONDS (default 5) of
// wall-clock time reads how many frames the player drew (requestAnimationFrame-driven: one draw
// per animation frame it was given, so the count falls below 60 per second when drawing is slower
// than the display's refresh).
import { chromium } from "playwright-core";
import { resolve } from "node:path";

const page_path = resolve(process.argv[2]);
const seconds = Number(process.argv[3] ?? 5);
const browser = await chromium.launch({ executablePath: "/usr/bin/chromium", headless: true,
  args: ["--no-sandbox"] });
const page = await browser.newPage({ viewport: { width: 1340, height: 900 } });
const opened = Date.now();
await page.goto(`file://${page_path}`);
await page.waitForFunction(() => window.regroupPlayer !== undefined);
const load_s = (Date.now() - opened) / 1000;
const before = await page.evaluate(() => window.regroupPlayer.frames);
await page.evaluate(() => window.regroupPlayer.play());
const started = Date.now();
await page.waitForTimeout(seconds * 1000);
const after = await page.evaluate(() => window.regroupPlayer.frames);
const elapsed = (Date.now() - started) / 1000;
const drones = await page.evaluate(() => window.regroupPlayer.positions().filter((p) => p).length);
console.log(JSON.stringify({ page: page_path, drones, load_s, fps: (after - before) / elapsed }));
await browser.close();
