"""The browser side of :mod:`.lod`: decode the stored levels, pick one per zoom, fill the Bokeh sources.

``LOD_JS`` defines ``window.dobtsmcLod.update(sources, ids, views, start, end)``: for each trace
the coarsest level with at least ``visible`` bins in ``[start, end]`` (else the finest),
only the bins in view (two on either side), its points placed as :func:`.lod.level_points`
places them (a ``band`` trace as the two edges of each bin's band; the view ``"abs"``, for a log
axis, as the largest ``|y|`` of each bin).  ``TOGGLE_JS`` switches a controller's lines in every
figure on or off (the check boxes above the figures).
"""

from __future__ import annotations

__all__ = ["LOD_JS", "TOGGLE_JS", "READY_CODE", "RANGE_CODE"]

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
  function points(tr, k, v, start, end, view) {
    // view "abs": the largest |y| per bin (a log axis); a "band" trace: the two edges of each bin's band
    const n = tr.n, nb = tr.levels[k][0], t0 = tr.t0, t1 = tr.t1;
    const abs = view === "abs", band = !abs && tr.style === "band";
    const out = band ? {x: [], y1: [], y2: []} : {x: [], y: []};
    function emit(x, a, b) {
      out.x.push(x);
      if (band) { out.y1.push(Math.min(a, b)); out.y2.push(Math.max(a, b)); }
      else out.y.push(abs ? Math.max(Math.abs(a), Math.abs(b)) : a);
    }
    if (nb >= n) {  // the samples themselves
      const i0 = Math.max(0, Math.floor((start - t0) / tr.dt) - 2), i1 = Math.min(n, Math.ceil((end - t0) / tr.dt) + 3);
      for (let i = i0; i < i1; i++) emit(t0 + tr.dt * i, v[i], v[i]);
      return out;
    }
    const w = (t1 - t0) / nb, per = (v.length - 2) / nb;  // as lod.level_points: the bins at their centres
    const i0 = Math.max(0, Math.floor((start - t0) / w) - 2), i1 = Math.min(nb, Math.ceil((end - t0) / w) + 2);
    if (i0 === 0) emit(t0, v[0], v[0]);
    for (let i = i0; i < i1; i++) {
      const c = t0 + (i + 0.5) * w, j = 1 + per * i;
      if (band || abs) emit(c, v[j], v[j + per - 1]);
      else for (let q = 0; q < per; q++) emit(c, v[j + q], v[j + q]);
    }
    if (i1 === nb) emit(t1, v[v.length - 1], v[v.length - 1]);
    return out;
  }
  function pick(tr, span) {
    const T = Math.max(tr.t1 - tr.t0, tr.dt), L = tr.levels, want = load().visible;
    let k = 0;
    while (k < L.length - 1 && L[k][0] * Math.min(span, T) / T < want) k++;
    return k;
  }
  function update(sources, ids, views, start, end) {
    const st = load();
    for (let j = 0; j < sources.length; j++) {
      const tr = st.traces[ids[j]];
      const a = Number.isFinite(start) ? start : tr.t0, b = Number.isFinite(end) && end > a ? end : tr.t1;
      const k = pick(tr, b - a);
      const pts = points(tr, k, level(ids[j], k), a, b, views[j]);
      for (const key in pts) pts[key] = new Float64Array(pts[key]);
      sources[j].data = pts;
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
window.dobtsmcLod.update(srcs, ids, views, xr.start, xr.end);
"""

RANGE_CODE = "window.dobtsmcLod.update(srcs, ids, views, xr.start, xr.end);"
