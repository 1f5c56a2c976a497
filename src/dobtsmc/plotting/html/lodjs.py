"""The browser side of :mod:`.lod`: decode the stored levels, pick one per zoom, fill the Bokeh sources.

``LOD_JS`` defines ``window.dobtsmcLod.update(sources, ids, start, end)``: for each trace
the coarsest level with at least ``visible`` bins in ``[start, end]`` (else the finest),
only the bins in view (two on either side), its points built as
:func:`.lod.level_points` builds them.  ``TOGGLE_JS`` switches a controller's lines in every
figure on or off (the check boxes above the figures).
"""

from __future__ import annotations

LOD_JS = r"""<script>
window.dobtsmcLod = (function () {
  let store = null; const cache = {};
  function load() {
    if (store === null) store = JSON.parse(document.getElementById("dobtsmc-lod").textContent);
    return store;
  }
  function decode(s) {
    const b = atob(s), u = new Uint8Array(b.length);
    for (let i = 0; i < b.length; i++) u[i] = b.charCodeAt(i);
    return new Float32Array(u.buffer);
  }
  function level(id, k) {
    const key = id + "#" + k;
    if (!(key in cache)) cache[key] = decode(load().traces[id].levels[k][1]);
    return cache[key];
  }
  function points(tr, k, v, start, end) {
    const n = tr.n, nb = tr.levels[k][0], t0 = tr.t0, dt = tr.dt;
    const s0 = (start - t0) / dt, s1 = (end - t0) / dt;
    const i0 = Math.max(0, Math.floor(s0 * nb / n) - 2), i1 = Math.min(nb, Math.ceil(s1 * nb / n) + 2);
    if (nb === n) {
      const x = new Float64Array(i1 - i0), y = new Float64Array(i1 - i0);
      for (let i = i0; i < i1; i++) { x[i - i0] = t0 + dt * i; y[i - i0] = v[i]; }
      return {x: x, y: y};
    }
    const x = new Float64Array(2 * (i1 - i0)), y = new Float64Array(2 * (i1 - i0));
    for (let i = i0, j = 0; i < i1; i++, j += 2) {
      x[j] = t0 + dt * Math.floor(i * n / nb); y[j] = v[2 * i];
      x[j + 1] = t0 + dt * (Math.floor((i + 1) * n / nb) - 1); y[j + 1] = v[2 * i + 1];
    }
    return {x: x, y: y};
  }
  function pick(tr, span) {
    const T = Math.max(tr.dt * (tr.n - 1), tr.dt), L = tr.levels, want = load().visible;
    let k = 0;
    while (k < L.length - 1 && L[k][0] * Math.min(span, T) / T < want) k++;
    return k;
  }
  function update(sources, ids, start, end) {
    const st = load();
    for (let j = 0; j < sources.length; j++) {
      const tr = st.traces[ids[j]];
      const T = tr.dt * (tr.n - 1);
      const a = Number.isFinite(start) ? start : tr.t0, b = Number.isFinite(end) && end > a ? end : tr.t0 + T;
      const k = pick(tr, b - a);
      sources[j].data = points(tr, k, level(ids[j], k), a, b);
      sources[j].tags = ["bins:" + tr.levels[k][0]];
    }
  }
  return {update: update, load: load};
})();
</script>"""

TOGGLE_JS = r"""<script>
function dobtsmcToggle(ctl, on) {
  const r = window.dobtsmcRenderers || {};
  for (const g of (r[ctl] || [])) g.visible = on;
}
</script>"""

READY_CODE = """
window.dobtsmcRenderers = {};
for (let i = 0; i < rends.length; i++) {
  (window.dobtsmcRenderers[ctls[i]] = window.dobtsmcRenderers[ctls[i]] || []).push(rends[i]);
}
window.dobtsmcLod.update(srcs, ids, xr.start, xr.end);
"""

RANGE_CODE = "window.dobtsmcLod.update(srcs, ids, xr.start, xr.end);"
