// A headless Chromium for the browser benchmarks (playback.js, whatif.js): puppeteer-core from
// NODE_PATH, CHROME_PATH or /usr/bin/chromium, a page of the given size ("1280x800").
"use strict";
const puppeteer = require("puppeteer-core");

async function open(size) {
  const [width, height] = size.split("x").map(Number);
  const browser = await puppeteer.launch({
    executablePath: process.env.CHROME_PATH || "/usr/bin/chromium",
    headless: true,
    args: ["--no-sandbox", "--disable-gpu", "--disable-background-networking",
           "--disable-component-update", "--no-first-run", `--window-size=${width},${height}`],
  });
  const page = await browser.newPage();
  await page.setViewport({ width, height });
  return { browser, page };
}

module.exports = { open };
