// Browser end-to-end check of web/dist: serve it on 127.0.0.1, load it in headless Chromium
// (playwright-core driving Debian's /usr/bin/chromium), let it run, take a screenshot, and check
// that the grains are drawn and the stress plot has data (the page title carries the app's status).
//   node web/e2e.mjs [seconds]      (after web/build.sh; prints the screenshot's path)
import { chromium } from 'playwright-core';
import { createServer } from 'http';
import { readFileSync, mkdtempSync } from 'fs';
import { join, extname } from 'path';
import { tmpdir } from 'os';
import { execFileSync } from 'child_process';

const dist = new URL('./dist/', import.meta.url).pathname;
const types = { '.html': 'text/html', '.js': 'text/javascript', '.wasm': 'application/wasm' };
const server = createServer((req, res) => {
  const path = join(dist, req.url === '/' ? 'index.html' : req.url.split('?')[0]);
  let body;
  try { body = readFileSync(path); } catch { res.writeHead(404); res.end(); return; }
  res.writeHead(200, { 'content-type': types[extname(path)] || 'application/octet-stream' });
  res.end(body);
}).listen(0, '127.0.0.1');
await new Promise(r => server.once('listening', r));
const url = `http://127.0.0.1:${server.address().port}/index.html`;
const seconds = Number(process.argv[2] || 20);
const ud = mkdtempSync(join(tmpdir(), 'grainlab-e2e-'));
const ctx = await chromium.launchPersistentContext(ud, {
  executablePath: '/usr/bin/chromium', headless: true, viewport: { width: 1280, height: 800 },
  args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run', '--disable-background-networking',
         '--disable-component-update', '--disable-sync', '--enable-unsafe-swiftshader'],
});
const page = await ctx.newPage();
const errors = [];
page.on('pageerror', e => errors.push(String(e)));
await page.goto(url);
// Poll the status once a second: when the pour has filled and settled (phase past "settling").
const t0 = Date.now();
let settledAfter = null;
while (Date.now() - t0 < seconds * 1000) {
  await page.waitForTimeout(1000);
  const t = await page.title();
  if (settledAfter === null && /phase (mobilizing|relaxing|measuring|done)/.test(t)) settledAfter = (Date.now() - t0) / 1000;
}
const shot = join(ud, 'grainlab-browser.png');
await page.screenshot({ path: shot });
const title = await page.title();
await ctx.close();
server.close();
console.log(`screenshot: ${shot}`);
console.log(`status: ${title}`);
console.log(settledAfter === null ? `not yet filled and settled after ${seconds} s` : `filled and settled after ${settledAfter.toFixed(0)} s of wall time`);
// The 3D view (middle of the page) must not be blank: its pixels must vary.
const sd = Number(execFileSync('/usr/bin/convert', [shot, '-crop', '700x600+300+100', '-colorspace', 'Gray', '-format', '%[fx:standard_deviation]', 'info:']).toString());
console.log(`3D view pixel standard deviation: ${sd.toFixed(4)}`);
const m = title.match(/(\d+) grains, (\d+) profile slabs, ([\d.e+-]+) particle-steps/);
const fail = [];
if (errors.length) fail.push(`page errors: ${errors.join('; ')}`);
if (!m || Number(m[1]) < 100) fail.push(`too few grains: "${title}"`);
if (!m || Number(m[2]) < 3) fail.push(`the plot has no data: "${title}"`);
if (!(sd > 0.05)) fail.push(`the 3D view looks blank (standard deviation ${sd})`);
if (fail.length) { console.error(fail.join('\n')); process.exit(1); }
console.log('browser end-to-end: 1 passed, 0 failed');
