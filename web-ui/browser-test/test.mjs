// The preview in a real browser (Debian's Chromium, driven by playwright-core; playwright's own
// browser download is not used): opens the service's `/`, waits for the app's first render,
// takes a screenshot, and checks that the image area is a picture (neither blank nor one
// colour, by pixel statistics) and that the page logged no errors.
//
// usage: node test.mjs URL SCREENSHOT.png
import { chromium } from 'playwright-core';

const [url, shot] = process.argv.slice(2);
if (!url || !shot) {
  console.error('usage: node test.mjs URL SCREENSHOT.png');
  process.exit(2);
}
const failures = [];
const check = (ok, what) => {
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${what}`);
  if (!ok) failures.push(what);
};

const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
  args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
    '--disable-background-networking', '--disable-component-update', '--disable-sync',
    // WebGL without a GPU: Chromium's software renderer.
    '--use-angle=swiftshader', '--enable-unsafe-swiftshader'],
});
let status = 'none';
try {
  const page = await browser.newPage({ viewport: { width: 1400, height: 900 } });
  const errors = [];
  page.on('console', (m) => { if (m.type() === 'error') errors.push(`console: ${m.text()}`); });
  page.on('pageerror', (e) => errors.push(`page error: ${e.message}`));
  page.on('requestfailed', (r) => errors.push(`request failed: ${r.url()} (${r.failure()?.errorText})`));
  page.on('response', (r) => { if (r.status() >= 400) errors.push(`HTTP ${r.status()} for ${r.url()}`); });

  const t0 = Date.now();
  await page.goto(url);
  // The app marks its canvas once the first render is on screen (or it failed); the page shows
  // its fallback if the app cannot start at all.
  await page.waitForFunction(() => {
    const c = document.getElementById('tessel_canvas');
    const f = document.getElementById('fallback');
    return (c && ['rendered', 'error'].includes(c.dataset.status)) || (f && f.style.display === 'block');
  }, null, { timeout: 180000, polling: 100 });
  const seconds = (Date.now() - t0) / 1000;
  const state = await page.evaluate(() => {
    const c = document.getElementById('tessel_canvas');
    const f = document.getElementById('fallback');
    return {
      status: c ? c.dataset.status : 'no canvas',
      rect: c ? c.dataset.imageRect : undefined,
      fallback: f && f.style.display === 'block' ? document.getElementById('fallback-why').textContent : null,
      title: document.title,
    };
  });
  status = state.status;
  console.log(`the page reached "${state.status}" ${seconds.toFixed(1)} s after it was opened (title: ${state.title})`);
  check(!state.fallback, `the egui preview runs (${state.fallback || 'no fallback page'})`);
  check(state.status === 'rendered', 'the first render is shown');
  // Let the frame after the render paint, then screenshot.
  await page.waitForTimeout(700);
  await page.screenshot({ path: shot });
  console.log(`screenshot: ${shot}`);
  check(!!state.rect, `the app reports where its image is (${state.rect})`);
  if (state.rect) {
    const [x, y, w, h] = state.rect.split(',').map(Number);
    check(w > 100 && h > 50, `the image area is large (${w}x${h} points)`);
    const png = await page.screenshot({ clip: { x, y, width: w, height: h } });
    const stats = await page.evaluate(async (b64) => {
      const img = new Image();
      img.src = `data:image/png;base64,${b64}`;
      await img.decode();
      const c = document.createElement('canvas');
      c.width = img.width; c.height = img.height;
      const g = c.getContext('2d');
      g.drawImage(img, 0, 0);
      const d = g.getImageData(0, 0, c.width, c.height).data;
      const colours = new Map();
      let sum = 0, sq = 0;
      const n = d.length / 4;
      for (let i = 0; i < d.length; i += 4) {
        const key = ((d[i] >> 3) << 10) | ((d[i + 1] >> 3) << 5) | (d[i + 2] >> 3);
        colours.set(key, (colours.get(key) || 0) + 1);
        const l = 0.2126 * d[i] + 0.7152 * d[i + 1] + 0.0722 * d[i + 2];
        sum += l; sq += l * l;
      }
      const mean = sum / n;
      const top = Math.max(...colours.values()) / n;
      return { n, distinct: colours.size, mean, std: Math.sqrt(Math.max(0, sq / n - mean * mean)), top };
    }, png.toString('base64'));
    console.log(`image area: ${stats.n} pixels, ${stats.distinct} distinct colours (5 bits per channel), `
      + `mean luminance ${stats.mean.toFixed(1)}, deviation ${stats.std.toFixed(1)}, commonest colour ${(stats.top * 100).toFixed(1)}%`);
    check(stats.distinct >= 200, 'the image area has many colours (not blank, not one colour)');
    check(stats.std >= 8, 'the image area has contrast');
    check(stats.top <= 0.6, 'no one colour covers most of the image area');
    check(stats.mean > 5 && stats.mean < 250, 'the image area is neither black nor white');
  }
  check(errors.length === 0, `the page logged no errors${errors.length ? `:\n  ${errors.join('\n  ')}` : ''}`);
} catch (e) {
  check(false, `the page could not be driven: ${e.message} (last status: ${status})`);
} finally {
  await browser.close();
}
// The closing line in cargo's words, so scripts/test.sh counts this test with the others.
console.log(`test result: ${failures.length ? 'FAILED' : 'ok'}. ${failures.length ? 0 : 1} passed; ${failures.length ? 1 : 0} failed (browser test)`);
process.exit(failures.length ? 1 : 0);
