/* glconform report page: result list with filters and sorting, the scene panel (reference | actual | difference
 * | categories, zoom, blink) and the pixel inspector.
 *
 * No network: data arrives through <script> files (FILES/index.js once; FILES/data/<d>.js, the details of every
 * result of a scene, when one of them is opened), because pages opened from file:// cannot fetch(). Pixel values come from raw planes packed in those files, not
 * from the <img> elements: file:// images taint canvases, and canvases premultiply alpha.
 * Every text from the run is inserted with textContent, never as HTML. */
(function () {
  'use strict';

  var G = window.glconform = window.glconform || {};
  var FILES = document.body.getAttribute('data-files') || '_report';
  // the verdict vocabulary arrives with the index (model.vocabulary(), from compare/verdict.py and run/)
  var V = null, FAILING = {}, VERDICT_CLASS = {};
  var FILTER_KEYS = ['verdict', 'expectation', 'category', 'backend', 'family', 'rule', 'search', 'sort'];

  var index = null;       // the JSON index: run facts and one compact entry per result
  var rowCache = [];      // result n -> its <tr>, built the first time it is shown
  var shown = [];         // entries passing the filters, in display order
  var details = {};       // n -> data file contents
  var waiting = {};       // n -> callbacks for a data file still loading
  var cur = null;         // the open scene panel's state
  var rendered = 0;       // how many of `shown` are in the table: rows are added a page at a time, because
  var PAGE = 200;         // laying out 2000 table rows at once costs the browser about half a second

  function $(id) { return document.getElementById(id); }

  function el(tag, attrs) {
    var node = document.createElement(tag);
    if (attrs) {
      Object.keys(attrs).forEach(function (k) {
        var v = attrs[k];
        if (v === null || v === undefined || v === false) return;
        if (k === 'text') node.textContent = v;
        else if (k === 'cls') node.className = v;
        else node.setAttribute(k, v);
      });
    }
    for (var i = 2; i < arguments.length; i++) {
      var c = arguments[i];
      if (c === null || c === undefined) continue;
      node.appendChild(typeof c === 'string' ? document.createTextNode(c) : c);
    }
    return node;
  }

  function rank(e) {
    var x = V.expectation_rank[e.expectation];
    return x !== undefined ? x : (V.verdict_rank[e.verdict] || 9);
  }

  function expectationClass(x) {
    var keys = Object.keys(V.expectations);
    for (var i = 0; i < keys.length; i++) if (V.expectations[keys[i]] === x) return 'x-' + keys[i];
    return '';
  }

  function badge(verdict) {
    return el('span', { cls: 'badge v-' + (VERDICT_CLASS[verdict] || 'unknown'), text: verdict });
  }

  function swatch(colour) {
    var s = el('span', { cls: 'swatch' });
    s.style.background = colour;
    return s;
  }

  /* ---------------- the result list ---------------- */

  function rowFor(e) {
    if (rowCache[e.n]) return rowCache[e.n];
    var cats = el('td', { cls: 'cats' });
    Object.keys(e.counts).forEach(function (name) {
      var chip = el('span', { cls: 'chip', title: name + ': ' + e.counts[name] + ' pixels' },
                    swatch(index.category_colours[name] || '#fff'), name + ' ' + e.counts[name]);
      cats.appendChild(chip);
    });
    var tr = el('tr', { cls: 'row v-' + (VERDICT_CLASS[e.verdict] || 'unknown'), 'data-n': String(e.n),
                        'data-verdict': e.verdict },
      el('td', { cls: 'id' }, el('a', { href: '#open=' + encodeURIComponent(e.id) + '&on=' +
                                             encodeURIComponent(e.backend), 'data-n': String(e.n), text: e.id })),
      el('td', { text: e.backend }),
      el('td', null, badge(e.verdict)),
      el('td', { cls: expectationClass(e.expectation), text: e.expectation, title: e.reason || null }),
      cats,
      el('td', { cls: 'num', text: e.pixels ? String(e.pixels) : '' }),
      el('td', { cls: 'num', text: e.worst ? String(e.worst) : '' }),
      el('td', { cls: 'msg', text: e.message, title: e.message }));
    rowCache[e.n] = tr;
    return tr;
  }

  function filters() {
    var f = { failures: $('f-failures').checked };
    FILTER_KEYS.forEach(function (k) { f[k] = $('f-' + k).value; });
    f.query = f.search.trim().toLowerCase();
    return f;
  }

  function haystack(e) {  // what the search box looks in: id, backend, message, rules, the expectation's reason
    if (e.hay === undefined) {
      e.hay = [e.id, e.backend, e.verdict, e.expectation, e.message, e.reason].concat(e.rules).join('\n').toLowerCase();
    }
    return e.hay;
  }

  function matches(e, f) {
    if (f.failures && !FAILING[e.verdict]) return false;
    if (f.verdict && e.verdict !== f.verdict) return false;
    if (f.expectation && e.expectation !== f.expectation) return false;
    if (f.category && !e.counts[f.category]) return false;
    if (f.backend && e.backend !== f.backend) return false;
    if (f.family && e.family !== f.family && e.sub !== f.family) return false;
    if (f.rule && e.rules.indexOf(f.rule) < 0) return false;
    if (f.query && haystack(e).indexOf(f.query) < 0) return false;
    return true;
  }

  function byText(a, b) { return a < b ? -1 : a > b ? 1 : 0; }

  var SORTS = {
    order: function (a, b) { return a.n - b.n; },
    id: function (a, b) { return byText(a.id, b.id) || byText(a.backend, b.backend); },
    backend: function (a, b) { return byText(a.backend, b.backend) || byText(a.id, b.id); },
    pixels: function (a, b) { return b.pixels - a.pixels || b.worst - a.worst || a.n - b.n; },
    worst: function (a, b) { return b.worst - a.worst || b.pixels - a.pixels || a.n - b.n; },
    severity: function (a, b) {  // unexplained failures first, then drivers before adapters, textbook algorithms
      return rank(a) - rank(b) || a.group - b.group || b.worst - a.worst || b.pixels - a.pixels ||
        byText(a.id, b.id) || a.n - b.n;
    }
  };

  function apply() {
    var t0 = performance.now();
    var f = filters();
    shown = index.results.filter(function (e) { return matches(e, f); });
    shown.sort(SORTS[f.sort] || SORTS.severity);
    rendered = Math.min(PAGE, shown.length);
    $('results-body').replaceChildren.apply($('results-body'), shown.slice(0, rendered).map(rowFor));
    $('results-empty').hidden = shown.length > 0;
    $('f-count').textContent = 'showing ' + shown.length + ' of ' + index.results.length;
    updateMore();
    writeHash();
    G.lastFilterMs = performance.now() - t0;
  }

  /* ---------------- the URL: filter state and the open result ---------------- */

  // #failures=1&backend=...&q=...&open=<scene id>&on=<backend>: a permalink by (backend, scene id), valid in any
  // run that has that result; #r=<n> (a result's place in this run) is still read.
  function readHash() {
    var p = new URLSearchParams(location.hash.replace(/^#/, ''));
    var values = { failures: p.get('failures') === '1', search: p.get('q') || '' };
    FILTER_KEYS.forEach(function (k) { if (k !== 'search' && p.get(k) !== null) values[k] = p.get(k); });
    var target = null;
    if (p.get('open') !== null) target = find(p.get('on') || '', p.get('open'));
    else if (/^\d+$/.test(p.get('r') || '') && index.results[+p.get('r')]) target = +p.get('r');
    return { filters: values, open: target };
  }

  function find(backend, id) {
    for (var i = 0; i < index.results.length; i++) {
      var e = index.results[i];
      if (e.id === id && (!backend || e.backend === backend)) return e.n;
    }
    return null;
  }

  function hashFor(openN) {
    var f = filters(), p = new URLSearchParams();
    if (f.failures) p.set('failures', '1');
    FILTER_KEYS.forEach(function (k) {
      if (k === 'sort' ? f.sort !== 'severity' : f[k]) p.set(k === 'search' ? 'q' : k, f[k]);
    });
    if (openN !== null && openN !== undefined) {
      p.set('open', index.results[openN].id);
      p.set('on', index.results[openN].backend);
    }
    return '#' + p.toString();
  }

  G.permalink = function (n) { return location.pathname + hashFor(n); };

  var writing = false;
  function writeHash() {
    var h = hashFor(cur ? cur.n : null);
    if (h === '#') h = '';
    if (h === location.hash || (!h && !location.hash)) return;
    writing = true;
    history.replaceState(null, '', location.pathname + location.search + h);
    writing = false;
  }

  function openResult(n) {
    history.pushState(null, '', location.pathname + location.search + hashFor(n));
    route();
  }

  function renderMore() {
    if (rendered >= shown.length) return;
    var next = shown.slice(rendered, rendered + PAGE);
    rendered += next.length;
    $('results-body').append.apply($('results-body'), next.map(rowFor));
    updateMore();
  }

  function updateMore() {
    var left = shown.length - rendered;
    $('results-more').hidden = left <= 0;
    $('more-rows').textContent = 'show ' + Math.min(PAGE, left) + ' more (' + left + ' not listed yet)';
  }

  function setFilters(values) {
    $('f-failures').checked = !!values.failures;
    FILTER_KEYS.forEach(function (k) {
      $('f-' + k).value = values[k] || (k === 'sort' ? 'severity' : '');
    });
    apply();
  }

  function bindList() {
    ['f-failures', 'f-verdict', 'f-expectation', 'f-category', 'f-backend', 'f-family', 'f-rule', 'f-sort'].forEach(
      function (id) { $(id).addEventListener('change', apply); });
    $('results-body').addEventListener('click', function (ev) {
      var a = ev.target.closest('a[data-n]');
      if (!a || ev.ctrlKey || ev.metaKey || ev.shiftKey) return;
      ev.preventDefault();
      openResult(+a.getAttribute('data-n'));
    });
    document.querySelectorAll('#matrix .expand').forEach(function (b) {
      b.addEventListener('click', function (ev) {
        ev.stopPropagation();
        var fam = b.getAttribute('data-family'), open = b.getAttribute('aria-expanded') !== 'true';
        b.setAttribute('aria-expanded', String(open));
        document.querySelectorAll('#matrix tr.sub').forEach(function (tr) {
          if (tr.getAttribute('data-parent') === fam) tr.hidden = !open;
        });
      });
    });
    $('f-search').addEventListener('input', apply);
    $('more-rows').addEventListener('click', renderMore);
    if (window.IntersectionObserver) {  // scrolling to the end of the list lists the next page
      new IntersectionObserver(function (seen) { if (seen[0].isIntersecting) renderMore(); })
        .observe($('results-more'));
    }
    $('filters').addEventListener('submit', function (ev) { ev.preventDefault(); });
    $('f-reset').addEventListener('click', function () { setFilters({}); });
    document.querySelectorAll('#results th[data-sort]').forEach(function (th) {
      th.addEventListener('click', function () { $('f-sort').value = th.getAttribute('data-sort'); apply(); });
    });
    var verdictOf = {};
    Object.keys(VERDICT_CLASS).forEach(function (v) { verdictOf[VERDICT_CLASS[v]] = v; });
    document.querySelectorAll('#matrix td.cell').forEach(function (td) {
      td.addEventListener('click', function (ev) {
        var n = ev.target.closest('.n');
        setFilters({ family: td.getAttribute('data-family'), backend: td.getAttribute('data-backend'),
                     verdict: n ? verdictOf[n.getAttribute('data-verdict')] : '' });
        $('results-section').scrollIntoView();
      });
    });
  }

  /* ---------------- loading a scene's data file ---------------- */

  G.registerDetail = function (n, data) {
    details[n] = data;
    (waiting[n] || []).forEach(function (w) { w.ok(data); });
    delete waiting[n];
  };

  function loadDetail(n) {
    return new Promise(function (ok, fail) {
      if (details[n]) { ok(details[n]); return; }
      if (waiting[n]) { waiting[n].push({ ok: ok, fail: fail }); return; }
      waiting[n] = [{ ok: ok, fail: fail }];
      var file = index.results[n] && index.results[n].d != null ? index.results[n].d : n;
      var s = el('script', { src: FILES + '/data/' + file + '.js' });
      s.onerror = function () {
        (waiting[n] || []).forEach(function (w) { w.fail(new Error('cannot load ' + s.src)); });
        delete waiting[n];
        s.remove();
      };
      document.head.appendChild(s);
    });
  }

  function inflate(b64) {
    var bin = atob(b64), bytes = new Uint8Array(bin.length);
    for (var i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
    var stream = new Blob([bytes]).stream().pipeThrough(new DecompressionStream('deflate'));
    return new Response(stream).arrayBuffer().then(function (buf) { return new Uint8Array(buf); });
  }

  function decodePlanes(planes) {
    var kinds = ['expected', 'actual', 'categories'];
    return Promise.all(kinds.map(function (k) {
      var p = planes[k];
      if (!p) return null;
      return inflate(p.data).then(function (data) { return { width: p.width, height: p.height, data: data }; });
    })).then(function (list) {
      var out = {};
      kinds.forEach(function (k, i) { out[k] = list[i]; });
      var e = out.expected, a = out.actual;
      if (e && a && e.width === a.width && e.height === a.height) {
        // per-pixel max channel difference, and the differing pixels in "next worst" order: first those whose
        // category fails (not match, not an allowed deviation), then the rest; largest difference first in
        // each group, ties by lowest index
        var count = e.width * e.height, diff = new Uint8Array(count), keys = [];
        var cats = out.categories && out.categories.width === e.width && out.categories.height === e.height ?
          out.categories.data : null;
        var lenientCat = new Uint8Array(256);
        index.lenient_categories.forEach(function (k) { lenientCat[k] = 1; });
        for (var i = 0; i < count; i++) {
          var o = 4 * i, d = 0;
          for (var c = 0; c < 4; c++) { var v = Math.abs(e.data[o + c] - a.data[o + c]); if (v > d) d = v; }
          diff[i] = d;
          var lenient = cats !== null && lenientCat[cats[i]] === 1;
          if (d > 0) keys.push(((lenient ? 256 : 0) + 255 - d) * count + i);
        }
        var order = Float64Array.from(keys).sort();
        out.diff = diff;
        out.order = Array.prototype.map.call(order, function (k) { return k % count; });
      } else {
        out.diff = null;
        out.order = [];
      }
      return out;
    });
  }

  /* ---------------- the scene panel ---------------- */

  function setControls(values) {
    $('f-failures').checked = !!values.failures;
    FILTER_KEYS.forEach(function (k) { $('f-' + k).value = values[k] || (k === 'sort' ? 'severity' : ''); });
  }

  var appliedKey = null;
  function route() {
    if (writing) return;
    var h = readHash();
    setControls(h.filters);
    if (h.open !== null) openPanel(h.open); else closePanel(false);
    var key = JSON.stringify(filters());
    if (key !== appliedKey) { appliedKey = key; apply(); } else writeHash();
  }

  function closePanel(updateHash) {
    if (!cur) return;
    if (cur.timer) clearInterval(cur.timer);
    cur = null;
    $('panel').hidden = true;
    $('panel').replaceChildren();
    $('panel').removeAttribute('data-pixels-ready');
    document.body.classList.remove('panel-open');
    if (updateHash) history.pushState(null, '', location.pathname + location.search + hashFor(null));
  }

  function openPanel(n) {
    if (cur && cur.n === n) return;
    if (cur && cur.timer) clearInterval(cur.timer);
    var e = index.results[n];
    cur = { n: n, entry: e, blink: false, zoom: 0, order: [], pos: -1, px: null, detail: null, timer: null,
            layers: { edges: true, segments: true, fragments: false, band: false, finding: true }, stretch: false,
            finding: null };
    var panel = $('panel'), card = el('div', { cls: 'card', id: 'panel-card' });
    card.replaceChildren(panelHeader(e), el('p', { cls: 'loading', text: 'loading scene data\u2026' }));
    panel.replaceChildren(card);
    panel.removeAttribute('data-pixels-ready');
    panel.hidden = false;
    panel.scrollTop = 0;
    document.body.classList.add('panel-open');
    var state = cur, t0 = performance.now();
    loadDetail(n).then(function (d) {
      return loadGeometry(d.geometry_file).then(function (g) { d.geometry = g; return d; });
    }).then(function (d) {
      if (cur !== state) return;
      renderPanel(d);
      return Promise.all([decodePlanes(d.planes), decodeGeometry(d.geometry)]).then(function (got) {
        if (cur !== state) return;
        var px = got[0];
        state.px = px;
        state.geo = got[1];
        state.order = px.order;
        drawDerived(d, px);
        $('worst-label').textContent = px.order.length ? px.order.length + ' differing pixels' :
          'no differing pixels';
        drawOverlays();
        var w = d.result.worst;
        if (w) showPixel(w.x, w.y, true);
        panel.setAttribute('data-pixels-ready', 'true');
        G.lastOpenMs = performance.now() - t0;  // data file, panel DOM and pixel planes (for benchmarks)
      });
    }).catch(function (err) {
      if (cur !== state) return;
      card.appendChild(el('p', { cls: 'warning', text: 'Scene data unavailable: ' + err.message }));
    });
  }

  function panelHeader(e) {
    return el('div', { cls: 'panel-head' },
      el('h2', { id: 'panel-title' }, el('span', { cls: 'scene-id', text: e.id })),
      el('div', { cls: 'panel-sub' },
        el('span', { cls: 'backend', text: e.backend }), ' ', badge(e.verdict), ' ',
        e.expectation ? el('span', { cls: 'expectation ' + expectationClass(e.expectation), id: 'panel-expectation',
                                     text: e.expectation }) : null),
      el('div', { cls: 'panel-nav' },
        el('a', { id: 'permalink', href: G.permalink(e.n), text: 'permalink',
                  title: 'this result by backend and scene id: valid in any run that has it' }),
        button('prev-failure', '\u2190 previous failure (p)', function () { stepFailure(-1); }),
        button('next-failure', 'next failure (n) \u2192', function () { stepFailure(1); }),
        button('close-panel', 'close (Esc)', function () { closePanel(true); })));
  }

  function button(id, text, onclick) {
    var b = el('button', { type: 'button', id: id, text: text });
    b.addEventListener('click', onclick);
    return b;
  }

  function defaultZoom(w, h) {
    // about 300 px per view, and the four views side by side when the window is wide enough
    var card = $('panel-card'), room = card ? (card.clientWidth - 60 - 3 * 16) / 4 : 300;
    var fit = Math.floor(Math.min(300 / Math.max(h, 1), room / Math.max(w, 1)));
    return Math.max(1, Math.min(16, fit));
  }

  function renderPanel(d) {
    cur.detail = d;
    var r = d.result, card = $('panel-card');
    var dims = d.planes.expected || d.planes.actual || d.planes.categories || { width: 1, height: 1 };
    cur.zoom = defaultZoom(dims.width, dims.height);
    var parts = [panelHeader(cur.entry)];
    if (d.description) parts.push(el('p', { cls: 'description', id: 'scene-description', text: d.description }));
    parts.push(el('p', { cls: 'verdict-text', text: r.message || '(no message)' }));
    if (r.expectation) {
      parts.push(el('p', { cls: 'why ' + expectationClass(r.expectation), id: 'expectation-reason' },
        el('strong', { text: r.expectation + ': ' }),
        r.expectation_reason || (r.expectation === V.expectations['new'] ?
          'not in the expected-failure list of ' + r.backend : '(the expectation file gives no reason)')));
    }
    d.warnings.forEach(function (w) { parts.push(el('p', { cls: 'warning', text: w })); });
    if (r.error) parts.push(el('h3', { text: 'backend error output' }), el('pre', { cls: 'error-output', text: r.error }));
    var p = d.planes;
    if (p.expected || p.actual || p.categories) {
      parts.push(toolbar(d), el('div', { cls: 'work' }, views(d), el('div', { cls: 'side' }, loupe(), inspector())));
    } else {
      parts.push(el('p', { cls: 'hint', id: 'no-images', text: 'No images were recorded for this result.' }));
    }
    parts.push(facts(d));
    card.replaceChildren.apply(card, parts);
    setZoom(cur.zoom);
  }

  function layerToggle(key, label, available) {
    var box = el('input', { type: 'checkbox', id: 'layer-' + key, disabled: available ? null : 'disabled' });
    box.checked = available && cur.layers[key];
    box.addEventListener('change', function () { cur.layers[key] = box.checked; drawOverlays(); });
    return el('label', { title: available ? null : 'not in this scene' }, box, ' ' + label);
  }

  function toolbar(d) {
    var zoom = el('input', { type: 'range', id: 'zoom', min: '1', max: '32', value: String(cur.zoom),
                             'aria-label': 'zoom' });
    zoom.addEventListener('input', function () { setZoom(+zoom.value); });
    var auto = el('input', { type: 'checkbox', id: 'blink-auto' });
    auto.addEventListener('change', function () {
      if (cur.timer) { clearInterval(cur.timer); cur.timer = null; }
      if (auto.checked) cur.timer = setInterval(toggleBlink, 500);
    });
    var g = d.geometry || {}, stretch = el('input', { type: 'checkbox', id: 'stretch' });
    stretch.addEventListener('change', function () { cur.stretch = stretch.checked; applyStretch(); });
    return el('div', { cls: 'toolbar' },
      el('span', { cls: 'group' }, 'zoom ', button('zoom-out', '\u2212', function () { zoomBy(-1); }), zoom,
         button('zoom-in', '+', function () { zoomBy(1); }), el('span', { id: 'zoom-label' })),
      el('span', { cls: 'group' }, button('blink', 'blink reference / actual (b)', toggleBlink),
         el('label', null, auto, ' auto')),
      el('span', { cls: 'group' }, button('next-worst', 'next worst pixel (w)', nextWorst),
         el('span', { id: 'worst-label', cls: 'hint', text: 'loading pixels\u2026' })),
      el('span', { cls: 'group', id: 'layers' }, 'overlay: ',
         layerToggle('edges', 'triangle edges', !!(g.edges && g.edges.length)),
         layerToggle('segments', 'line segments', !!(g.segments && g.segments.length)),
         layerToggle('fragments', 'diamond-exit fragments', !!g.fragments),
         layerToggle('band', 'tie band (don\u2019t care)', !!g.band_mask),
         layerToggle('finding', 'finding pixels', true),
         el('label', { title: 'stretch the darkest..brightest values to 0..255 (hit counts of additive meshes)' },
            stretch, ' stretch contrast (hit count)')));
  }

  function inspector() {
    function row(label, id) { return el('tr', null, el('th', { text: label }), el('td', { id: id })); }
    return el('table', { id: 'inspector', cls: 'inspector' },
      el('caption', { text: 'pixel inspector (hover an image; window coordinates, origin lower left)' }),
      el('tbody', null, row('window x, y', 'insp-xy'), row('reference RGBA', 'insp-expected'),
         row('actual RGBA', 'insp-actual'), row('difference', 'insp-diff'), row('category', 'insp-category')));
  }

  var LOUPE_CELLS = 15, LOUPE_PX = 12;  // the loupe: 15 x 15 pixels around the selected one, 12 screen px each

  function loupe() {
    var size = LOUPE_CELLS * LOUPE_PX, canvases = ['expected', 'actual', 'categories'].map(function (k) {
      var c = el('canvas', { id: 'loupe-' + k, width: String(size), height: String(size), cls: 'loupe-canvas' });
      c.addEventListener('click', function (ev) {
        if (!cur.mark) return;
        var rect = c.getBoundingClientRect(), h = (LOUPE_CELLS - 1) / 2;
        var dx = Math.floor((ev.clientX - rect.left) / rect.width * LOUPE_CELLS) - h;
        var dy = h - Math.floor((ev.clientY - rect.top) / rect.height * LOUPE_CELLS);
        showPixel(cur.mark.x + dx, cur.mark.y + dy, true);
      });
      return el('figure', { cls: 'loupe-view' }, el('figcaption', { text: k === 'expected' ? 'reference' : k }), c);
    });
    return el('section', { id: 'loupe', cls: 'loupe' },
      el('h3', { text: 'loupe (click a pixel to move; # covered, . clear, - missing, + extra, ~ colour differs)' }),
      el('div', { cls: 'loupe-views' }, canvases[0], canvases[1], canvases[2]),
      el('pre', { id: 'loupe-ascii', cls: 'ascii' }));
  }

  function figure(kind, caption, url, dims, extra) {
    var pane = el('div', { cls: 'pane' }), scroller = el('div', { cls: 'pane-scroll' }, pane);
    if (url && dims) {
      var img = el('img', { src: url, alt: caption, 'data-kind': kind, 'data-w': String(dims.width),
                            'data-h': String(dims.height), draggable: 'false', decoding: 'async' });
      img.addEventListener('mousemove', function (ev) { hover(img, ev); });
      img.addEventListener('click', function (ev) { hover(img, ev, true); });
      var masks = el('canvas', { cls: 'masks', width: String(dims.width), height: String(dims.height) });
      var svg = document.createElementNS('http://www.w3.org/2000/svg', 'svg');
      svg.setAttribute('class', 'vectors');
      svg.setAttribute('viewBox', '0 0 ' + dims.width + ' ' + dims.height);
      svg.setAttribute('preserveAspectRatio', 'none');
      pane.append(img, masks, svg, el('div', { cls: 'marker', hidden: 'hidden' }));
    } else {
      pane.appendChild(el('div', { cls: 'missing', text: extra && extra.missing || 'no image' }));
    }
    return el('figure', { cls: 'view', id: 'view-' + kind },
              el('figcaption', { id: 'caption-' + kind, text: caption }), scroller, extra && extra.below);
  }

  function views(d) {
    var p = d.planes, u = d.images;
    var size = p.expected || p.actual;
    var heatExtra = { missing: d.heat_max === 0 ? 'identical: no differing pixel' :
                      'no difference map (an image is missing or the sizes differ)' };
    var heat = d.heat_max > 0 && p.expected && p.actual;  // drawn from the planes once they are inflated
    if (heat) {
      var bar = el('div', { cls: 'scale-bar' });
      bar.style.background = index.heat_gradient;
      var floorPct = (index.heat_floor * 100).toFixed(1) + '%';
      var one = el('span', { cls: 'tick', text: '1' });
      one.style.left = floorPct;
      heatExtra.below = el('div', { cls: 'scale', id: 'heat-scale' }, bar,
        el('div', { cls: 'ticks' }, el('span', { cls: 'tick', text: '0' }), one,
           el('span', { cls: 'tick end', id: 'heat-max', text: String(d.heat_max) })),
        el('div', { cls: 'hint', text: 'max per-channel difference (LSB), stretched to the worst pixel' }));
    }
    var legend = el('ul', { cls: 'legend', id: 'legend' });
    Object.keys(d.map_counts).forEach(function (name) {
      legend.appendChild(el('li', null, swatch(index.category_colours[name] || '#fff'),
                            name + ': ' + d.map_counts[name]));
    });
    var catExtra = { missing: p.categories ? 'every pixel matches' : 'no category map', below: legend };
    var actualView = figure('actual', 'actual', u.actual, p.actual, { missing: 'no actual image' });
    return el('div', { cls: 'views' },
      figure('expected', 'reference', u.expected, p.expected, { missing: 'no reference image' }),
      actualView,
      heat ? figure('heat', 'difference', BLANK, size, heatExtra) :
        u.difference ? figure('heat', 'difference (from the run)', u.difference, size, {}) :
          figure('heat', 'difference', null, null, heatExtra),
      figure('categories', 'categories', p.categories && Object.keys(d.map_counts).length ? BLANK : null,
             p.categories, catExtra));
  }

  function kvTable(obj, id) {
    if (!obj || !Object.keys(obj).length) return el('p', { cls: 'hint', id: id, text: '(none)' });
    var body = el('tbody');
    Object.keys(obj || {}).forEach(function (k) {
      var v = obj[k];
      body.appendChild(el('tr', null, el('th', { text: k }),
                          el('td', { text: typeof v === 'string' ? v : JSON.stringify(v) })));
    });
    return el('table', { cls: 'kv', id: id }, body);
  }

  function pixelList(list) {
    var pix = (list || []).slice(0, 12).map(function (p) { return '(' + p[0] + ', ' + p[1] + ')'; }).join(' ');
    if ((list || []).length > 12) pix += ' \u2026 ' + list.length + ' in all';
    return pix;
  }

  function findingsTable(r) {
    var tb = el('tbody');
    r.findings.forEach(function (f, k) {
      var copy = button('copy-' + k, 'copy', function (ev) { ev.stopPropagation(); copyFinding(k); });
      copy.className = 'copy';
      var tr = el('tr', { cls: 'finding', 'data-k': String(k), tabindex: '0',
                          title: 'mark its pixels on every pane and move the loupe there' },
        el('td', null, swatch(index.category_colours[f.category] || '#fff'), f.category),
        el('td', { text: f.rule }), el('td', { text: f.message }), el('td', { cls: 'pix', text: pixelList(f.pixels) }),
        el('td', null, copy));
      tr.addEventListener('click', function () { selectFinding(k); });
      tr.addEventListener('keydown', function (ev) { if (ev.key === 'Enter') selectFinding(k); });
      tb.appendChild(tr);
    });
    return el('table', { cls: 'findings', id: 'findings' },
      el('thead', null, el('tr', null, el('th', { text: 'category' }), el('th', { text: 'rule' }),
         el('th', { text: 'message' }), el('th', { text: 'pixels (x, y)' }), el('th'))), tb);
  }

  function statistics(d) {
    var stats = {}, r = d.result;
    Object.keys(r.stats || {}).forEach(function (k) {
      if (k !== 'subpixel_bits' && k !== 'reference_bits') stats[k] = r.stats[k];
    });
    var b = d.bits || {}, declared = b.backend;
    stats['reference subpixel bits'] = b.reference === null || b.reference === undefined ? '?' : String(b.reference);
    stats[r.backend + ' subpixel bits'] = declared === null || declared === undefined ? 'not declared' :
      declared === 0 ? '0 (integer vertex positions)' : String(declared);
    return kvTable(stats, 'stats');
  }

  function facts(d) {
    var r = d.result, box = el('div', { cls: 'facts' });
    if (r.worst) {
      var w = r.worst;
      box.appendChild(el('section', null, el('h3', { text: 'worst pixel (from the verdict)' }),
        el('p', null, 'x ' + w.x + ', y ' + w.y + ': reference ' + (w.expected || []).join(', ') + ', actual ' +
           (w.actual || []).join(', ') + ', difference ' + w.difference + ' (' + w.category + ') ',
           button('goto-worst', 'show', function () { showPixel(w.x, w.y, true); }))));
    }
    var report = el('section', { cls: 'bug-report' }, el('h3', { text: 'for a bug report' }),
      button('copy-result', 'copy as text', function () { copyFinding(null); }), ' ',
      d.repro ? el('a', { id: 'export-repro', href: d.repro, download: 'repro.c',
                          title: 'a standalone C program that draws this scene with GL and prints the pixels ' +
                                 'around the finding' }, 'export repro (C)') :
        d.repro_command ? el('span', { id: 'repro-command' }, 'repro program (C), in the report\'s folder: ',
                             el('code', { text: d.repro_command })) :
        el('span', { cls: 'hint', id: 'no-repro', text: 'repro programs: Mesa OSMesa and EGL backends' }),
      el('textarea', { id: 'copy-text', readonly: 'readonly', rows: '8', hidden: 'hidden',
                       'aria-label': 'the copied text' }));
    box.appendChild(report);
    if (r.findings && r.findings.length) {
      box.appendChild(el('section', { cls: 'wide' }, el('h3', { text: 'findings (click one to mark its pixels)' }),
                         findingsTable(r)));
    }
    var params = Object.keys(r.parameters || {}).length ? r.parameters : (d.scene && d.scene.parameters) || {};
    box.appendChild(el('section', null, el('h3', { text: 'scene parameters' }), kvTable(params, 'parameters')));
    box.appendChild(el('section', null, el('h3', { text: 'tolerance' }), kvTable(r.tolerance, 'tolerance')));
    box.appendChild(el('section', null, el('h3', { text: 'pixel counts by category' }), kvTable(r.counts, 'counts')));
    box.appendChild(el('section', null, el('h3', { text: 'statistics' }), statistics(d)));
    box.appendChild(el('section', null, el('h3', { text: 'result' }), kvTable({
      'scene id': r.scene_id, 'scene hash': r.scene_hash, 'family': r.family, 'backend': r.backend,
      'verdict': r.verdict, 'expectation': r.expectation || '(none)', 'duration (s)': r.duration_s
    }, 'result-facts')));
    if (d.scene_file) {
      box.appendChild(el('section', { cls: 'scene-json' }, el('h3', { text: 'scene' }),
                         el('a', { href: d.scene_file, text: 'scene (JSON)' })));
    } else if (d.scene) {
      box.appendChild(el('details', { cls: 'scene-json' }, el('summary', { text: 'scene (JSON)' }),
                         el('pre', { text: JSON.stringify(d.scene, null, 2) })));
    }
    return box;
  }

  /* ---------------- geometry overlays and findings ---------------- */

  function decodeGeometry(g) {
    if (!g) return Promise.resolve({});
    var masks = ['fragments', 'band_mask'];
    return Promise.all(masks.map(function (k) { return g[k] ? inflate(g[k].data) : null; })).then(function (list) {
      return { fragments: list[0], band: list[1] };
    });
  }

  function findingMask(k) {
    var f = cur.detail.result.findings[k], set = {};
    (f.pixels || []).forEach(function (p) { set[p[0] + ',' + p[1]] = 'f'; });
    (f.reference_pixels || []).forEach(function (p) { if (!set[p[0] + ',' + p[1]]) set[p[0] + ',' + p[1]] = 'r'; });
    return set;
  }

  var LAYER_RGBA = { band: [255, 255, 255, 70], f: [255, 0, 255, 230],
                     r: [0, 229, 255, 200] };

  function paintMasks(canvas, w, h) {
    var ctx = canvas.getContext('2d'), img = ctx.createImageData(w, h), out = img.data, geo = cur.geo || {};
    function put(plane, rgba) {
      for (var i = 0; i < plane.length; i++) {
        if (!plane[i]) continue;
        var x = i % w, y = (i - x) / w, o = 4 * ((h - 1 - y) * w + x);
        out[o] = rgba[0]; out[o + 1] = rgba[1]; out[o + 2] = rgba[2]; out[o + 3] = rgba[3];
      }
    }
    if (cur.layers.band && geo.band) put(geo.band, LAYER_RGBA.band);
    if (cur.layers.finding && cur.finding !== null) {
      var set = findingMask(cur.finding);
      Object.keys(set).forEach(function (key) {
        var xy = key.split(','), x = +xy[0], y = +xy[1], rgba = LAYER_RGBA[set[key]];
        if (x < 0 || y < 0 || x >= w || y >= h) return;
        var o = 4 * ((h - 1 - y) * w + x);
        out[o] = rgba[0]; out[o + 1] = rgba[1]; out[o + 2] = rgba[2]; out[o + 3] = rgba[3];
      });
    }
    ctx.putImageData(img, 0, 0);
  }

  function vectorPath(list, h) {
    var parts = [];
    for (var i = 0; i + 3 < list.length; i += 4) {
      parts.push('M' + list[i] + ' ' + (h - list[i + 1]) + 'L' + list[i + 2] + ' ' + (h - list[i + 3]));
    }
    return parts.join('');
  }

  function fragmentDots(plane, w, h) {
    // the diamond-exit fragments expected: a dot at each pixel centre (white, outlined: visible on any colour)
    var parts = [];
    for (var i = 0; i < plane.length; i++) {
      if (!plane[i]) continue;
      var x = i % w, y = (i - x) / w, cy = h - 1 - y + 0.5;
      parts.push('M' + (x + 0.3) + ' ' + cy + 'a0.2 0.2 0 1 0 0.4 0a0.2 0.2 0 1 0 -0.4 0');
    }
    return parts.join('');
  }

  function drawOverlays() {
    if (!cur || !cur.detail) return;
    var g = cur.detail.geometry || {}, geo = cur.geo || {};
    $('panel').querySelectorAll('.pane').forEach(function (pane) {
      var img = pane.querySelector('img'), canvas = pane.querySelector('canvas.masks'), svg = pane.querySelector('svg');
      if (!img || !canvas) return;
      var w = +img.getAttribute('data-w'), h = +img.getAttribute('data-h');
      paintMasks(canvas, w, h);
      svg.replaceChildren();
      [['edges', 'edge'], ['segments', 'segment']].forEach(function (pair) {
        if (!cur.layers[pair[0]] || !g[pair[0]] || !g[pair[0]].length) return;
        var path = document.createElementNS('http://www.w3.org/2000/svg', 'path');
        path.setAttribute('d', vectorPath(g[pair[0]], h));
        path.setAttribute('class', pair[1]);
        path.setAttribute('vector-effect', 'non-scaling-stroke');
        svg.appendChild(path);
      });
      if (cur.layers.fragments && geo.fragments && geo.fragments.length === w * h) {
        var dots = document.createElementNS('http://www.w3.org/2000/svg', 'path');
        dots.setAttribute('d', fragmentDots(geo.fragments, w, h));
        dots.setAttribute('class', 'fragment');
        dots.setAttribute('vector-effect', 'non-scaling-stroke');
        svg.appendChild(dots);
      }
    });
    drawLoupe();
  }

  function selectFinding(k) {
    cur.finding = k;
    cur.layers.finding = true;
    var box = $('layer-finding');
    if (box) box.checked = true;
    document.querySelectorAll('#findings tr.finding').forEach(function (tr) {
      tr.classList.toggle('selected', +tr.getAttribute('data-k') === k);
    });
    var f = cur.detail.result.findings[k], first = (f.pixels || [])[0] || (f.reference_pixels || [])[0];
    drawOverlays();
    if (first) showPixel(first[0], first[1], true);
  }

  /* ---------------- loupe, neighbourhood text, copy ---------------- */

  function covered(rgbaValue, clear) {
    return rgbaValue && (rgbaValue[0] !== clear[0] || rgbaValue[1] !== clear[1] || rgbaValue[2] !== clear[2] ||
                         rgbaValue[3] !== clear[3]);
  }

  function clearColour() {
    var s = cur.detail.scene || cur.scene, c = (s && s.clear_color) || [0, 0, 0, 1];
    return c.map(function (v) { return Math.round(Math.max(0, Math.min(1, v)) * 255); });
  }

  function asciiArt(x, y, radius) {
    // piglit-style: one character per pixel, top row first; then the differing pixels' values
    var px = cur.px, clear = clearColour(), lines = [], diffs = [];
    var x0 = Math.max(0, x - radius), x1 = Math.min(px.expected.width - 1, x + radius);
    var y0 = Math.max(0, y - radius), y1 = Math.min(px.expected.height - 1, y + radius);
    var head = '      ';
    for (var cx = x0; cx <= x1; cx++) head += String(cx % 10);
    lines.push(head + '   (x mod 10)');
    for (var cy = y1; cy >= y0; cy--) {
      var row = ('     ' + cy).slice(-5) + ' ';
      for (cx = x0; cx <= x1; cx++) {
        var e = rgba(px.expected, cx, cy), a = rgba(px.actual, cx, cy);
        var ce = covered(e, clear), ca = covered(a, clear), same = e && a && e.join() === a.join();
        var ch = same ? (ce ? '#' : '.') : ce && !ca ? '-' : ca && !ce ? '+' : '~';
        row += ch;
        if (!same && e && a) diffs.push('  (' + cx + ', ' + cy + ') reference ' + e.join(',') + ' actual ' + a.join(','));
      }
      lines.push(row + (cy === y ? '  <- y ' + y : ''));
    }
    lines.push('# covered in both, . clear in both, ~ covered in both, colour differs,',
               '- only in the reference (missing), + only in the actual (extra)');
    return lines.join('\n') + (diffs.length ? '\ndiffering pixels:\n' + diffs.slice(0, 40).join('\n') +
      (diffs.length > 40 ? '\n  \u2026 ' + diffs.length + ' in all' : '') : '');
  }

  function drawLoupe() {
    if (!cur || !cur.px || !cur.mark || !$('loupe')) return;
    var px = cur.px, x = cur.mark.x, y = cur.mark.y, h = (LOUPE_CELLS - 1) / 2, g = cur.detail.geometry || {};
    var colours = {};
    index.categories.forEach(function (name, i) { colours[i + 1] = index.category_colours[name]; });
    ['expected', 'actual', 'categories'].forEach(function (kind) {
      var c = $('loupe-' + kind), ctx = c.getContext('2d'), plane = px[kind];
      ctx.fillStyle = '#16191d';
      ctx.fillRect(0, 0, c.width, c.height);
      for (var j = 0; j < LOUPE_CELLS; j++) {
        for (var i = 0; i < LOUPE_CELLS; i++) {
          var qx = x - h + i, qy = y + h - j;
          if (!plane || qx < 0 || qy < 0 || qx >= plane.width || qy >= plane.height) continue;
          if (kind === 'categories') {
            var cat = plane.data[qy * plane.width + qx];
            ctx.fillStyle = cat ? colours[cat] || '#fff' : '#2a2f35';
          } else {
            var v = rgba(plane, qx, qy), s = stretchScale();
            ctx.fillStyle = 'rgb(' + [0, 1, 2].map(function (k) { return Math.min(255, Math.round(v[k] * s)); }) + ')';
          }
          ctx.fillRect(i * LOUPE_PX, j * LOUPE_PX, LOUPE_PX - 1, LOUPE_PX - 1);
        }
      }
      var frags = cur.layers.fragments && cur.geo && cur.geo.fragments;
      if (frags && plane) {
        ctx.fillStyle = '#fff';
        ctx.strokeStyle = '#000';
        ctx.lineWidth = 1;
        for (j = 0; j < LOUPE_CELLS; j++) {
          for (i = 0; i < LOUPE_CELLS; i++) {
            var fx = x - h + i, fy = y + h - j;
            if (fx < 0 || fy < 0 || fx >= plane.width || fy >= plane.height || !frags[fy * plane.width + fx]) continue;
            ctx.beginPath();
            ctx.arc((i + 0.5) * LOUPE_PX, (j + 0.5) * LOUPE_PX, LOUPE_PX * 0.2, 0, 2 * Math.PI);
            ctx.fill();
            ctx.stroke();
          }
        }
      }
      ctx.strokeStyle = '#00e5ff';
      ctx.lineWidth = 2;
      ctx.strokeRect(h * LOUPE_PX - 1, h * LOUPE_PX - 1, LOUPE_PX + 1, LOUPE_PX + 1);
      // the geometry in loupe coordinates: pixel centre (x + 0.5, y + 0.5) is the cell's centre
      ctx.strokeStyle = '#ffeb3b';
      ctx.lineWidth = 1.5;
      [['edges', g.edges], ['segments', g.segments]].forEach(function (pair) {
        if (!cur.layers[pair[0]] || !pair[1]) return;
        var list = pair[1];
        ctx.beginPath();
        for (var k = 0; k + 3 < list.length; k += 4) {
          ctx.moveTo((list[k] - x + h) * LOUPE_PX, (y + h + 1 - list[k + 1]) * LOUPE_PX);
          ctx.lineTo((list[k + 2] - x + h) * LOUPE_PX, (y + h + 1 - list[k + 3]) * LOUPE_PX);
        }
        ctx.stroke();
      });
    });
    $('loupe-ascii').textContent = asciiArt(x, y, 3);
  }

  function loadScene() {
    var d = cur.detail;
    if (d.scene) return Promise.resolve(d.scene);
    if (!d.scene_file) return Promise.resolve(null);
    if (scenes[d.scene_file]) return Promise.resolve(scenes[d.scene_file]);
    return new Promise(function (ok) {
      sceneWaiting[d.scene_file] = ok;
      var s = el('script', { src: d.scene_file.replace(/\.json$/, '.js') });
      s.onerror = function () { ok(null); };
      document.head.appendChild(s);
    });
  }

  var scenes = {}, sceneWaiting = {}, geometries = {}, geometryWaiting = {};

  function loadGeometry(url) {  // one file per scene, reference bits and tie band, shared by the backends
    if (!url) return Promise.resolve(null);
    if (geometries[url]) return Promise.resolve(geometries[url]);
    return new Promise(function (ok) {
      (geometryWaiting[url] = geometryWaiting[url] || []).push(ok);
      if (geometryWaiting[url].length > 1) return;
      var s = el('script', { src: url });
      s.onerror = function () { (geometryWaiting[url] || []).forEach(function (f) { f(null); }); delete geometryWaiting[url]; };
      document.head.appendChild(s);
    });
  }

  G.registerGeometry = function (url, g) {
    geometries[url] = g;
    (geometryWaiting[url] || []).forEach(function (f) { f(g); });
    delete geometryWaiting[url];
  };
  G.registerScene = function (url, scene) {
    scenes[url] = scene;
    if (sceneWaiting[url]) { sceneWaiting[url](scene); delete sceneWaiting[url]; }
  };

  function copyFinding(k) {
    var state = cur;
    return loadScene().then(function (scene) {
      if (cur !== state) return;
      cur.scene = scene;
      var d = cur.detail, r = d.result, f = k === null ? null : r.findings[k], b = index.backend_info[r.backend] || {};
      var at = f && (f.pixels || [])[0] || (r.worst ? [r.worst.x, r.worst.y] : cur.mark ? [cur.mark.x, cur.mark.y] : null);
      var text = ['glconform: ' + r.scene_id + ' on ' + r.backend + ': ' + r.verdict +
                  (r.expectation ? ' (' + r.expectation + ')' : ''),
                  r.message];
      if (f) text.push('rule: ' + f.rule + ' (' + f.category + '): ' + f.message);
      else r.findings.forEach(function (g) { text.push('rule: ' + g.rule + ' (' + g.category + '): ' + g.message); });
      if (r.expectation_reason) text.push('known: ' + r.expectation_reason);
      text.push('GL_VENDOR: ' + (b.vendor || '?'), 'GL_RENDERER: ' + (b.renderer || '?'),
                'GL_VERSION: ' + (b.version || '?'), 'GL_SUBPIXEL_BITS: ' + (b.subpixel_bits === null ||
                b.subpixel_bits === undefined ? '?' : b.subpixel_bits) + '; reference rendered at ' +
                (d.bits && d.bits.reference) + ' subpixel bits');
      if (at && cur.px && cur.px.expected) {
        text.push('', 'around (' + at[0] + ', ' + at[1] + '), window coordinates, origin lower left:',
                  asciiArt(at[0], at[1], 4));
      }
      text.push('', 'scene (JSON):', scene ? JSON.stringify(scene) : '(not recorded)');
      var area = $('copy-text');
      area.value = text.join('\n');
      area.hidden = false;
      area.select();
      var done = function () { area.setAttribute('data-copied', 'true'); };
      if (navigator.clipboard && navigator.clipboard.writeText) {
        navigator.clipboard.writeText(area.value).then(done, function () {
          try { document.execCommand('copy'); } catch (err) { /* the text stays selected in the box */ }
          done();
        });
      } else {
        try { document.execCommand('copy'); } catch (err) { /* the text stays selected in the box */ }
        done();
      }
    });
  }

  /* ---------------- zoom, blink, inspector ---------------- */

  function setZoom(z) {
    if (!cur || !cur.detail) return;
    cur.zoom = Math.max(1, Math.min(32, z | 0));
    $('panel').querySelectorAll('.pane').forEach(function (pane) {
      var img = pane.querySelector('img');
      if (!img) return;
      var w = (+img.getAttribute('data-w') * cur.zoom) + 'px', h = (+img.getAttribute('data-h') * cur.zoom) + 'px';
      pane.querySelectorAll('img, canvas, svg').forEach(function (node) { node.style.width = w; node.style.height = h; });
    });
    var range = $('zoom'), label = $('zoom-label');
    if (range) range.value = String(cur.zoom);
    if (label) label.textContent = cur.zoom + '\u00d7';
    if (cur.mark) { placeMarkers(cur.mark.x, cur.mark.y); scrollToMark(); }
  }

  function zoomBy(step) { if (cur) setZoom(cur.zoom + step); }

  function stretchScale() {
    if (!cur.stretch || !cur.px || !cur.px.actual) return 1;
    if (!cur.px.peak) {
      var peak = 1, a = cur.px.actual.data, e = cur.px.expected ? cur.px.expected.data : a;
      for (var i = 0; i < a.length; i++) if ((i & 3) !== 3) { if (a[i] > peak) peak = a[i]; if (e[i] > peak) peak = e[i]; }
      cur.px.peak = peak;
    }
    return 255 / cur.px.peak;
  }

  // an empty picture for the heat map and the overlay until the planes they are drawn from are inflated
  var BLANK = 'data:image/gif;base64,R0lGODlhAQABAIAAAAAAAP///yH5BAEAAAAALAAAAAABAAEAAAIBRAA7';

  function planeUrl(w, h, paint) {
    // an opaque w x h PNG: paint(i, rgba, o) sets the RGB of plane pixel i (bottom-up rows) at rgba[o..o+2]
    var c = el('canvas', { width: String(w), height: String(h) }), ctx = c.getContext('2d');
    var img = ctx.createImageData(w, h);
    for (var i = 0; i < w * h; i++) {
      var x = i % w, y = (i - x) / w, o = 4 * ((h - 1 - y) * w + x);
      paint(i, img.data, o);
      img.data[o + 3] = 255;
    }
    ctx.putImageData(img, 0, 0);
    return c.toDataURL();
  }

  function stretchedUrl(plane) {
    var s = stretchScale();
    return planeUrl(plane.width, plane.height, function (i, out, o) {
      for (var k = 0; k < 3; k++) out[o + k] = Math.min(255, Math.round(plane.data[4 * i + k] * s));
    });
  }

  function rint(v) {  // numpy's rint (halves to even), as the report's Python side rounds
    var r = Math.round(v);
    return r - v === 0.5 && r % 2 !== 0 ? r - 1 : r;
  }

  function interp(x, xs, ys) {  // numpy.interp's arithmetic, for the heat map's stops
    var last = xs.length - 1, j = 0;
    if (x <= xs[0]) return ys[0];
    if (x >= xs[last]) return ys[last];
    while (x >= xs[j + 1]) j++;
    return (ys[j + 1] - ys[j]) / (xs[j + 1] - xs[j]) * (x - xs[j]) + ys[j];
  }

  function heatUrl(px, peak) {
    // images.heat_map: the per-pixel difference stretched to the worst pixel, from HEAT_FLOOR up, through the stops
    var stops = index.heat_stops, xs = stops.map(function (s) { return s[0]; }), lut = new Uint8Array(3 * 256);
    for (var v = 0; v < 256; v++) {
      var t = v > 0 ? index.heat_floor + (1 - index.heat_floor) * (v / peak) : 0;
      for (var c = 0; c < 3; c++) lut[3 * v + c] = rint(interp(t, xs, stops.map(function (s) { return s[1][c]; })));
    }
    return planeUrl(px.expected.width, px.expected.height, function (i, out, o) {
      var k = 3 * px.diff[i];
      out[o] = lut[k]; out[o + 1] = lut[k + 1]; out[o + 2] = lut[k + 2];
    });
  }

  function overlayUrl(px) {
    // images.category_overlay: each category's colour over a dimmed grey of the reference (else the actual image)
    var cats = px.categories, w = cats.width, h = cats.height, base = px.expected || px.actual, o = index.overlay;
    if (base && (base.width !== w || base.height !== h)) base = null;
    var palette = [[0, 0, 0]].concat(index.categories.map(function (name) {
      var hex = index.category_colours[name];
      return [1, 3, 5].map(function (k) { return parseInt(hex.slice(k, k + 2), 16); });
    }), [[255, 255, 255]]);  // an index past the categories (a corrupt map): white, as UNKNOWN_COLOUR
    return planeUrl(w, h, function (i, out, k) {
      var cat = Math.min(cats.data[i], palette.length - 1), rgb;
      if (cat > 0) {
        rgb = palette[cat];
      } else {
        var g = o.grey;
        if (base) {
          var b = base.data;
          g = rint(o.grey + (b[4 * i] * o.luma[0] + b[4 * i + 1] * o.luma[1] + b[4 * i + 2] * o.luma[2]) * o.gain);
        }
        rgb = [g, g, g];
      }
      out[k] = rgb[0]; out[k + 1] = rgb[1]; out[k + 2] = rgb[2];
    });
  }

  function drawDerived(d, px) {
    var heat = document.querySelector('#view-heat img[data-kind="heat"]');
    if (heat && heat.getAttribute('src') === BLANK && px.diff) heat.src = heatUrl(px, d.heat_max);
    var cats = document.querySelector('#view-categories img');
    if (cats && cats.getAttribute('src') === BLANK && px.categories) cats.src = overlayUrl(px);
  }

  function imageUrl(kind) {
    var u = cur.detail.images;
    if (!cur.stretch || !cur.px || !cur.px[kind]) return u[kind];
    cur.stretched = cur.stretched || {};
    if (!cur.stretched[kind]) cur.stretched[kind] = stretchedUrl(cur.px[kind]);
    return cur.stretched[kind];
  }

  function applyStretch() {
    var ref = document.querySelector('#view-expected img'), act = document.querySelector('#view-actual img');
    if (ref) ref.src = imageUrl('expected');
    if (act) act.src = imageUrl(cur.blink ? 'expected' : 'actual');
    var gain = cur.stretch ? ' (stretched \u00d7' + stretchScale().toFixed(1) + ')' : '';
    $('caption-expected').textContent = 'reference' + gain;
    $('caption-actual').textContent = (cur.blink ? 'reference (blink)' : 'actual') + gain;
    drawLoupe();
  }

  function toggleBlink() {
    if (!cur || !cur.detail) return;
    var u = cur.detail.images, img = document.querySelector('#view-actual img');
    if (!img || !u.expected || !u.actual) return;
    cur.blink = !cur.blink;
    img.src = imageUrl(cur.blink ? 'expected' : 'actual');
    img.setAttribute('data-showing', cur.blink ? 'expected' : 'actual');
    $('caption-actual').textContent = cur.blink ? 'reference (blink)' : 'actual';
    $('view-actual').classList.toggle('blinking', cur.blink);
    $('blink').setAttribute('aria-pressed', String(cur.blink));
  }

  function hover(img, ev, select) {
    var rect = img.getBoundingClientRect();
    var w = +img.getAttribute('data-w'), h = +img.getAttribute('data-h');
    var col = Math.floor((ev.clientX - rect.left) / rect.width * w);
    var row = Math.floor((ev.clientY - rect.top) / rect.height * h);
    if (col < 0 || row < 0 || col >= w || row >= h) return;
    showPixel(col, h - 1 - row, false);  // window y counts from the bottom row (GL's lower-left origin)
  }

  function rgba(plane, x, y) {
    if (!plane || x < 0 || y < 0 || x >= plane.width || y >= plane.height) return null;
    var o = 4 * (y * plane.width + x), d = plane.data;
    return [d[o], d[o + 1], d[o + 2], d[o + 3]];
  }

  function showPixel(x, y, scroll) {
    if (!cur) return;
    cur.mark = { x: x, y: y };
    placeMarkers(x, y);
    if (scroll) scrollToMark();
    $('insp-xy').textContent = 'x ' + x + ', y ' + y;
    var px = cur.px;
    if (!px) { $('insp-expected').textContent = 'loading pixels\u2026'; return; }
    var e = rgba(px.expected, x, y), a = rgba(px.actual, x, y);
    fillColour($('insp-expected'), e);
    fillColour($('insp-actual'), a);
    if (e && a && px.diff) {
      var signed = [0, 1, 2, 3].map(function (c) { var s = a[c] - e[c]; return (s > 0 ? '+' : '') + s; });
      $('insp-diff').textContent = px.diff[y * px.expected.width + x] + '  (actual \u2212 reference: ' +
        signed.join(', ') + ')';
    } else {
      $('insp-diff').textContent = '\u2014';
    }
    drawLoupe();
    var cat = px.categories && x < px.categories.width && y < px.categories.height ?
      px.categories.data[y * px.categories.width + x] : null;
    var cell = $('insp-category');
    if (cat === null) { cell.textContent = '\u2014'; return; }
    var name = cat === 0 ? 'match' : index.categories[cat - 1] || 'unknown (' + cat + ')';
    cell.replaceChildren(swatch(index.category_colours[name] || '#fff'), name);
  }

  function fillColour(cell, value) {
    if (!value) { cell.textContent = '\u2014'; return; }
    var s = swatch('rgba(' + value[0] + ',' + value[1] + ',' + value[2] + ',' + (value[3] / 255) + ')');
    cell.replaceChildren(s, value.join(', '));
  }

  function placeMarkers(x, y) {
    var z = cur.zoom;
    $('panel').querySelectorAll('.pane').forEach(function (pane) {
      var img = pane.querySelector('img'), m = pane.querySelector('.marker');
      if (!img || !m) return;
      var h = +img.getAttribute('data-h'), w = +img.getAttribute('data-w');
      if (x < 0 || y < 0 || x >= w || y >= h) { m.hidden = true; return; }
      m.hidden = false;
      m.style.left = (x * z) + 'px';
      m.style.top = ((h - 1 - y) * z) + 'px';
      m.style.width = m.style.height = z + 'px';
    });
  }

  function scrollToMark() {
    // each pane scrolls by itself (it clips at high zoom): centre the marked pixel in every one
    if (!cur || !cur.mark) return;
    $('panel').querySelectorAll('.pane-scroll').forEach(function (box) {
      var img = box.querySelector('img');
      if (!img) return;
      var h = +img.getAttribute('data-h'), z = cur.zoom;
      box.scrollLeft = Math.max(0, (cur.mark.x + 0.5) * z - box.clientWidth / 2);
      box.scrollTop = Math.max(0, (h - 1 - cur.mark.y + 0.5) * z - box.clientHeight / 2);
    });
  }

  function nextWorst() {
    if (!cur || !cur.order.length) return;
    cur.pos = (cur.pos + 1) % cur.order.length;
    var i = cur.order[cur.pos], w = cur.px.expected.width;
    var x = i % w, y = (i - x) / w;
    showPixel(x, y, true);
    $('worst-label').textContent = 'pixel ' + (cur.pos + 1) + ' of ' + cur.order.length + ' (difference ' +
      cur.px.diff[i] + ')';
  }

  function stepFailure(dir) {
    var fails = shown.filter(function (e) { return FAILING[e.verdict]; });
    if (!fails.length) return;
    var target;
    if (!cur) {
      target = dir > 0 ? fails[0] : fails[fails.length - 1];
    } else {
      var pos = shown.indexOf(cur.entry), i;
      if (pos < 0) { target = fails[0]; } else {
        for (i = 1; i <= shown.length && !target; i++) {
          var e = shown[((pos + dir * i) % shown.length + shown.length) % shown.length];
          if (FAILING[e.verdict]) target = e;
        }
      }
    }
    if (target) openResult(target.n);
  }

  function onKey(ev) {
    if (ev.ctrlKey || ev.metaKey || ev.altKey) return;
    var t = ev.target, tag = t && t.tagName;
    if (tag === 'TEXTAREA' || tag === 'SELECT' ||
        (tag === 'INPUT' && t.type !== 'checkbox' && t.type !== 'range')) return;
    var handled = true;
    switch (ev.key) {
      case 'n': stepFailure(1); break;
      case 'p': stepFailure(-1); break;
      case 'b': toggleBlink(); break;
      case 'w': nextWorst(); break;
      case '+': case '=': zoomBy(1); break;
      case '-': zoomBy(-1); break;
      case 'Escape': closePanel(true); break;
      default: handled = false;
    }
    if (handled) ev.preventDefault();
  }

  /* ---------------- start ---------------- */

  G.registerIndex = function (data) {
    var t0 = performance.now();
    index = data;
    V = data.vocabulary;
    V.failing.forEach(function (v) { FAILING[v] = true; });
    VERDICT_CLASS = V.verdict_keys;
    bindList();
    document.addEventListener('keydown', onKey);
    window.addEventListener('hashchange', route);
    window.addEventListener('popstate', route);
    $('panel').addEventListener('click', function (ev) { if (ev.target === $('panel')) closePanel(true); });
    route();
    G.startMs = performance.now() - t0;
    document.body.setAttribute('data-ready', 'true');
  };
  G.apply = apply;
  G.showPixel = showPixel;
}());
