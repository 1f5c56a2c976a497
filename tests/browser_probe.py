"""Open a report.html in headless Chromium (Debian's ``chromium``, driven by Playwright) and measure it.

Shared by tests/plotting/test_report_html_browser.py and benchmarks/bench_report_html.py.  The network
is blocked (offline context, every http(s)/ws request aborted); every request the page makes
besides its own file is recorded, as is every console error and uncaught exception.  The browser
runs with a temporary home, configuration and cache folder (:func:`browser_env`, removed afterwards).
"""

from __future__ import annotations

import os
import shutil
import tempfile
import time

CHROMIUM = os.environ.get("DOBTSMC_CHROMIUM") or shutil.which("chromium") or "/usr/bin/chromium"
ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]

# every Bokeh figure: its renderers with data, and the non-white pixels of its canvases (shadow DOM included)
FIGURES_JS = """() => {
  const figs = [];
  for (const d of Bokeh.documents) for (const m of d.all_models) if (m.type === "Figure") figs.push(m);
  const views = [];
  function walk(v) { views.push(v); for (const c of (v.child_views || [])) walk(c); }
  for (const d of Bokeh.documents) for (const r of Object.values(Bokeh.index)) walk(r);
  return figs.map((f) => {
    const rs = f.renderers.filter((r) => r.type === "GlyphRenderer");
    const v = views.find((x) => x.model === f);
    let ink = 0;
    if (v && v.canvas_view) {
      const c = v.canvas_view.primary.canvas, g = c.getContext("2d"), px = g.getImageData(0, 0, c.width, c.height).data;
      for (let i = 0; i < px.length; i += 16) if (px[i] < 235 || px[i + 1] < 235 || px[i + 2] < 235) ink++;
    }
    return {renderers: rs.length, filled: rs.filter((r) => r.data_source.get_length() > 0).length, ink: ink};
  });
}"""

XRANGE_JS = """() => {
  for (const m of Bokeh.documents[0].all_models) if (m.type === "Range1d") return [m.start, m.end];
  return null;
}"""

BINS_JS = """() => {
  for (const m of Bokeh.documents[0].all_models)
    if (m.type === "ColumnDataSource" && m.tags.length) return [m.tags[0], m.get_length()];
  return null;
}"""


def browser_env(home: str) -> dict:
    """The browser's environment: its home, configuration, cache and data folders inside ``home`` (a temporary
    folder), so that it writes nothing to the user's ``~/.config/chromium``, ``~/.cache/dconf`` or ``~/.pki``."""
    env = dict(os.environ, HOME=home)
    for var, sub in (("XDG_CONFIG_HOME", "config"), ("XDG_CACHE_HOME", "cache"), ("XDG_DATA_HOME", "data")):
        env[var] = os.path.join(home, sub)
        os.makedirs(env[var], exist_ok=True)
    env["XDG_RUNTIME_DIR"] = os.path.join(home, "runtime")
    os.makedirs(env["XDG_RUNTIME_DIR"], mode=0o700, exist_ok=True)
    return env


def browser_missing() -> "str | None":
    """Why the browser checks cannot run here (``None`` when they can)."""
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return "playwright is not installed (pip install 'dobtsmc[test]')"
    if not os.path.exists(CHROMIUM):
        return f"no Chromium at {CHROMIUM} (apt-get install -y chromium, or set DOBTSMC_CHROMIUM)"
    return None


def _zoom(page) -> dict:
    """Drag over 10 % of the first figure's width (its active tool: a time-axis box zoom)."""
    before = page.evaluate(XRANGE_JS)
    bins_before = page.evaluate(BINS_JS)
    box = page.evaluate(
        """() => { const vs = []; function walk(v) { vs.push(v); for (const c of (v.child_views || [])) walk(c); }
        for (const r of Object.values(Bokeh.index)) walk(r);
        const v = vs.find((x) => x.model.type === "Figure"); const r = v.el.getBoundingClientRect();
        return [r.x, r.y, r.width, r.height]; }"""
    )
    x, y, w, h = box
    page.mouse.move(x + 0.40 * w, y + 0.5 * h)
    page.mouse.down()
    page.mouse.move(x + 0.45 * w, y + 0.5 * h, steps=5)
    page.mouse.move(x + 0.50 * w, y + 0.5 * h, steps=5)
    page.mouse.up()
    page.wait_for_timeout(300)
    return {"before": before, "after": page.evaluate(XRANGE_JS), "bins": (bins_before, page.evaluate(BINS_JS))}


def probe(
    path: str, *, zoom: bool = False, screenshot: "str | None" = None, full_page: bool = False, then=None
) -> dict:
    """Load ``path`` from ``file://`` with the network blocked; returns load time, requests, errors, figures
    (and ``then(page)``'s result as ``"then"``)."""
    from playwright.sync_api import sync_playwright

    url = "file://" + os.path.abspath(path)
    out = {"requests": [], "errors": [], "idle_s": None}
    with tempfile.TemporaryDirectory(prefix="dobtsmc-chromium-") as home, sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS, env=browser_env(home))
        try:
            ctx = browser.new_context(offline=True, viewport={"width": 1400, "height": 900})
            ctx.route("**/*", lambda route: route.abort() if route.request.url != url else route.continue_())
            page = ctx.new_page()
            t0 = time.perf_counter()
            page.on("request", lambda r: r.url != url and out["requests"].append(r.url))
            page.on("console", lambda m: _console(m, out, t0))
            page.on("pageerror", lambda e: out["errors"].append(f"pageerror: {e}"))
            page.goto(url, wait_until="load")
            out["load_event_s"] = time.perf_counter() - t0
            page.wait_for_function("() => !window.Bokeh || Bokeh.documents.every((d) => d.is_idle)", timeout=60_000)
            out["load_s"] = time.perf_counter() - t0
            out["figures"] = page.evaluate("() => window.Bokeh ? null : []") or page.evaluate(FIGURES_JS)
            if zoom:
                out["zoom"] = _zoom(page)
            if screenshot:
                page.screenshot(path=screenshot, full_page=full_page)
            if then is not None:
                out["then"] = then(page)
        finally:
            browser.close()
    return out


def _console(msg, out, t0):
    if msg.type == "error":
        out["errors"].append(f"console: {msg.text}")
    elif "document idle" in msg.text and out["idle_s"] is None:
        out["idle_s"] = time.perf_counter() - t0
