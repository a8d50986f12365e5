/* glconform report page: result list with filters and sorting, the scene panel (reference | actual | difference
 * | categories, zoom, blink) and the pixel inspector.
 *
 * No network: data arrives through <script> files (FILES/index.js once, FILES/data/<n>.js when a scene is opened)
 * because pages opened from file:// cannot fetch(). Pixel values come from raw planes packed in those files, not
 * from the <img> elements: file:// images taint canvases, and canvases premultiply alpha.
 * Every text from the run is inserted with textContent, never as HTML. */
(function () {
  'use strict';

  var G = window.glconform = window.glconform || {};
  var FILES = document.body.getAttribute('data-files') || '_report';
  var FAILING = { 'fail': true, 'error': true };
  var VERDICT_CLASS = { 'pass': 'pass', 'pass (allowed deviation)': 'allowed', 'fail': 'fail', 'error': 'error',
                        'skip': 'skip' };
  var RANK = { 'error': 1, 'fail': 1, 'pass (allowed deviation)': 3, 'pass': 4, 'skip': 5 };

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
    if (e.expectation === 'new failure') return 0;
    if (e.expectation === 'expected failure') return 2;
    if (e.expectation === 'unexpected pass') return 2.5;
    return RANK[e.verdict] || 9;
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
      el('td', { cls: 'id' }, el('a', { href: '#r=' + e.n, text: e.id })),
      el('td', { text: e.backend }),
      el('td', null, badge(e.verdict)),
      el('td', { cls: e.expectation ? 'x-' + e.expectation.split(' ')[0] : '', text: e.expectation }),
      cats,
      el('td', { cls: 'num', text: e.pixels ? String(e.pixels) : '' }),
      el('td', { cls: 'num', text: e.worst ? String(e.worst) : '' }),
      el('td', { cls: 'msg', text: e.message, title: e.message }));
    rowCache[e.n] = tr;
    return tr;
  }

  function filters() {
    return {
      failures: $('f-failures').checked, verdict: $('f-verdict').value, expectation: $('f-expectation').value,
      category: $('f-category').value, backend: $('f-backend').value, family: $('f-family').value,
      search: $('f-search').value.trim().toLowerCase(), sort: $('f-sort').value
    };
  }

  function matches(e, f) {
    if (f.failures && !FAILING[e.verdict]) return false;
    if (f.verdict && e.verdict !== f.verdict) return false;
    if (f.expectation && e.expectation !== f.expectation) return false;
    if (f.category && !e.counts[f.category]) return false;
    if (f.backend && e.backend !== f.backend) return false;
    if (f.family && e.family !== f.family) return false;
    if (f.search && e.id.toLowerCase().indexOf(f.search) < 0) return false;
    return true;
  }

  function byText(a, b) { return a < b ? -1 : a > b ? 1 : 0; }

  var SORTS = {
    order: function (a, b) { return a.n - b.n; },
    id: function (a, b) { return byText(a.id, b.id) || byText(a.backend, b.backend); },
    backend: function (a, b) { return byText(a.backend, b.backend) || byText(a.id, b.id); },
    pixels: function (a, b) { return b.pixels - a.pixels || b.worst - a.worst || a.n - b.n; },
    worst: function (a, b) { return b.worst - a.worst || b.pixels - a.pixels || a.n - b.n; },
    severity: function (a, b) {
      return rank(a) - rank(b) || b.worst - a.worst || b.pixels - a.pixels || byText(a.id, b.id) || a.n - b.n;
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
    G.lastFilterMs = performance.now() - t0;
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
    ['verdict', 'expectation', 'category', 'backend', 'family', 'search'].forEach(function (k) {
      $('f-' + k).value = values[k] || '';
    });
    apply();
  }

  function bindList() {
    ['f-failures', 'f-verdict', 'f-expectation', 'f-category', 'f-backend', 'f-family', 'f-sort'].forEach(
      function (id) { $(id).addEventListener('change', apply); });
    $('f-search').addEventListener('input', apply);
    $('more-rows').addEventListener('click', renderMore);
    if (window.IntersectionObserver) {  // scrolling to the end of the list lists the next page
      new IntersectionObserver(function (seen) { if (seen[0].isIntersecting) renderMore(); })
        .observe($('results-more'));
    }
    $('filters').addEventListener('submit', function (ev) { ev.preventDefault(); });
    $('f-reset').addEventListener('click', function () { setFilters({}); $('f-sort').value = 'severity'; apply(); });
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
      var s = el('script', { src: FILES + '/data/' + n + '.js' });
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

  function route() {
    var m = /^#r=(\d+)$/.exec(location.hash);
    if (m && index.results[+m[1]]) openPanel(+m[1]);
    else closePanel(false);
  }

  function closePanel(updateHash) {
    if (!cur) return;
    if (cur.timer) clearInterval(cur.timer);
    cur = null;
    $('panel').hidden = true;
    $('panel').replaceChildren();
    document.body.classList.remove('panel-open');
    if (updateHash) history.pushState(null, '', location.pathname + location.search);
  }

  function openPanel(n) {
    if (cur && cur.n === n) return;
    if (cur && cur.timer) clearInterval(cur.timer);
    var e = index.results[n];
    cur = { n: n, entry: e, blink: false, zoom: 0, order: [], pos: -1, px: null, detail: null, timer: null };
    var panel = $('panel'), card = el('div', { cls: 'card', id: 'panel-card' });
    card.replaceChildren(panelHeader(e), el('p', { cls: 'loading', text: 'loading scene data\u2026' }));
    panel.replaceChildren(card);
    panel.hidden = false;
    panel.scrollTop = 0;
    document.body.classList.add('panel-open');
    var state = cur, t0 = performance.now();
    loadDetail(n).then(function (d) {
      if (cur !== state) return;
      renderPanel(d);
      return decodePlanes(d.planes).then(function (px) {
        if (cur !== state) return;
        state.px = px;
        state.order = px.order;
        $('worst-label').textContent = px.order.length ? px.order.length + ' differing pixels' :
          'no differing pixels';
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
        e.expectation ? el('span', { cls: 'expectation x-' + e.expectation.split(' ')[0], text: e.expectation }) : null),
      el('div', { cls: 'panel-nav' },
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
    var card = $('panel-card'), room = card ? (card.clientWidth - 60 - 3 * 16) / 4 : 300;  // 20 px for a scrollbar to come
    var fit = Math.floor(Math.min(300 / Math.max(h, 1), room / Math.max(w, 1)));
    return Math.max(1, Math.min(16, fit));
  }

  function renderPanel(d) {
    cur.detail = d;
    var r = d.result, card = $('panel-card');
    var dims = d.planes.expected || d.planes.actual || d.planes.categories || { width: 1, height: 1 };
    cur.zoom = defaultZoom(dims.width, dims.height);
    var parts = [panelHeader(cur.entry), el('p', { cls: 'verdict-text', text: r.message || '(no message)' })];
    d.warnings.forEach(function (w) { parts.push(el('p', { cls: 'warning', text: w })); });
    if (r.error) parts.push(el('h3', { text: 'backend error output' }), el('pre', { cls: 'error-output', text: r.error }));
    var p = d.planes;
    if (p.expected || p.actual || p.categories) {
      parts.push(toolbar(), el('div', { cls: 'work' }, views(d), inspector()));
    } else {
      parts.push(el('p', { cls: 'hint', id: 'no-images', text: 'No images were recorded for this result.' }));
    }
    parts.push(facts(d));
    card.replaceChildren.apply(card, parts);
    setZoom(cur.zoom);
  }

  function toolbar() {
    var zoom = el('input', { type: 'range', id: 'zoom', min: '1', max: '32', value: String(cur.zoom),
                             'aria-label': 'zoom' });
    zoom.addEventListener('input', function () { setZoom(+zoom.value); });
    var auto = el('input', { type: 'checkbox', id: 'blink-auto' });
    auto.addEventListener('change', function () {
      if (cur.timer) { clearInterval(cur.timer); cur.timer = null; }
      if (auto.checked) cur.timer = setInterval(toggleBlink, 500);
    });
    return el('div', { cls: 'toolbar' },
      el('span', { cls: 'group' }, 'zoom ', button('zoom-out', '\u2212', function () { zoomBy(-1); }), zoom,
         button('zoom-in', '+', function () { zoomBy(1); }), el('span', { id: 'zoom-label' })),
      el('span', { cls: 'group' }, button('blink', 'blink reference / actual (b)', toggleBlink),
         el('label', null, auto, ' auto')),
      el('span', { cls: 'group' }, button('next-worst', 'next worst pixel (w)', nextWorst),
         el('span', { id: 'worst-label', cls: 'hint', text: 'loading pixels\u2026' })));
  }

  function inspector() {
    function row(label, id) { return el('tr', null, el('th', { text: label }), el('td', { id: id })); }
    return el('table', { id: 'inspector', cls: 'inspector' },
      el('caption', { text: 'pixel inspector (hover an image; window coordinates, origin lower left)' }),
      el('tbody', null, row('window x, y', 'insp-xy'), row('reference RGBA', 'insp-expected'),
         row('actual RGBA', 'insp-actual'), row('difference', 'insp-diff'), row('category', 'insp-category')));
  }

  function figure(kind, caption, url, dims, extra) {
    var pane = el('div', { cls: 'pane' });
    if (url && dims) {
      var img = el('img', { src: url, alt: caption, 'data-kind': kind, 'data-w': String(dims.width),
                            'data-h': String(dims.height), draggable: 'false', decoding: 'async' });
      img.addEventListener('mousemove', function (ev) { hover(img, ev); });
      pane.appendChild(img);
      pane.appendChild(el('div', { cls: 'marker', hidden: 'hidden' }));
    } else {
      pane.appendChild(el('div', { cls: 'missing', text: extra && extra.missing || 'no image' }));
    }
    return el('figure', { cls: 'view', id: 'view-' + kind },
              el('figcaption', { id: 'caption-' + kind, text: caption }), pane, extra && extra.below);
  }

  function views(d) {
    var p = d.planes, u = d.images;
    var size = p.expected || p.actual;
    var heatExtra = { missing: d.heat_max === 0 ? 'identical: no differing pixel' :
                      'no difference map (an image is missing or the sizes differ)' };
    if (u.heat) {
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
      u.heat ? figure('heat', 'difference', u.heat, size, heatExtra) :
        u.difference ? figure('heat', 'difference (from the run)', u.difference, size, {}) :
          figure('heat', 'difference', null, null, heatExtra),
      figure('categories', 'categories', u.categories, p.categories, catExtra));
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

  function facts(d) {
    var r = d.result, box = el('div', { cls: 'facts' });
    if (r.worst) {
      var w = r.worst;
      box.appendChild(el('section', null, el('h3', { text: 'worst pixel (from the verdict)' }),
        el('p', null, 'x ' + w.x + ', y ' + w.y + ': reference ' + (w.expected || []).join(', ') + ', actual ' +
           (w.actual || []).join(', ') + ', difference ' + w.difference + ' (' + w.category + ') ',
           button('goto-worst', 'show', function () { showPixel(w.x, w.y); }))));
    }
    if (r.findings && r.findings.length) {
      var tb = el('tbody');
      r.findings.forEach(function (f) {
        var pix = (f.pixels || []).slice(0, 12).map(function (p) { return '(' + p[0] + ', ' + p[1] + ')'; }).join(' ');
        if ((f.pixels || []).length > 12) pix += ' \u2026 ' + f.pixels.length + ' in all';
        tb.appendChild(el('tr', null, el('td', null, swatch(index.category_colours[f.category] || '#fff'), f.category),
                          el('td', { text: f.rule }), el('td', { text: f.message }), el('td', { cls: 'pix', text: pix })));
      });
      box.appendChild(el('section', null, el('h3', { text: 'findings' }),
        el('table', { cls: 'findings', id: 'findings' },
           el('thead', null, el('tr', null, el('th', { text: 'category' }), el('th', { text: 'rule' }),
              el('th', { text: 'message' }), el('th', { text: 'pixels (x, y)' }))), tb)));
    }
    var params = Object.keys(r.parameters || {}).length ? r.parameters : (d.scene && d.scene.parameters) || {};
    box.appendChild(el('section', null, el('h3', { text: 'scene parameters' }), kvTable(params, 'parameters')));
    box.appendChild(el('section', null, el('h3', { text: 'tolerance' }), kvTable(r.tolerance, 'tolerance')));
    box.appendChild(el('section', null, el('h3', { text: 'pixel counts by category' }), kvTable(r.counts, 'counts')));
    if (r.stats && Object.keys(r.stats).length) {
      box.appendChild(el('section', null, el('h3', { text: 'statistics' }), kvTable(r.stats, 'stats')));
    }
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

  /* ---------------- zoom, blink, inspector ---------------- */

  function setZoom(z) {
    if (!cur || !cur.detail) return;
    cur.zoom = Math.max(1, Math.min(32, z | 0));
    $('panel').querySelectorAll('.pane img').forEach(function (img) {
      img.style.width = (+img.getAttribute('data-w') * cur.zoom) + 'px';
      img.style.height = (+img.getAttribute('data-h') * cur.zoom) + 'px';
    });
    var range = $('zoom'), label = $('zoom-label');
    if (range) range.value = String(cur.zoom);
    if (label) label.textContent = cur.zoom + '\u00d7';
    if (cur.mark) placeMarkers(cur.mark.x, cur.mark.y);
  }

  function zoomBy(step) { if (cur) setZoom(cur.zoom + step); }

  function toggleBlink() {
    if (!cur || !cur.detail) return;
    var u = cur.detail.images, img = document.querySelector('#view-actual img');
    if (!img || !u.expected || !u.actual) return;
    cur.blink = !cur.blink;
    img.src = cur.blink ? u.expected : u.actual;
    img.setAttribute('data-showing', cur.blink ? 'expected' : 'actual');
    $('caption-actual').textContent = cur.blink ? 'reference (blink)' : 'actual';
    $('view-actual').classList.toggle('blinking', cur.blink);
    $('blink').setAttribute('aria-pressed', String(cur.blink));
  }

  function hover(img, ev) {
    var rect = img.getBoundingClientRect();
    var w = +img.getAttribute('data-w'), h = +img.getAttribute('data-h');
    var col = Math.floor((ev.clientX - rect.left) / rect.width * w);
    var row = Math.floor((ev.clientY - rect.top) / rect.height * h);
    if (col < 0 || row < 0 || col >= w || row >= h) return;
    showPixel(col, h - 1 - row);  // window y counts from the bottom row (GL's lower-left origin)
  }

  function rgba(plane, x, y) {
    if (!plane || x >= plane.width || y >= plane.height) return null;
    var o = 4 * (y * plane.width + x), d = plane.data;
    return [d[o], d[o + 1], d[o + 2], d[o + 3]];
  }

  function showPixel(x, y) {
    if (!cur) return;
    cur.mark = { x: x, y: y };
    placeMarkers(x, y);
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
      if (x >= w || y >= h) { m.hidden = true; return; }
      m.hidden = false;
      m.style.left = (x * z) + 'px';
      m.style.top = ((h - 1 - y) * z) + 'px';
      m.style.width = m.style.height = z + 'px';
    });
  }

  function nextWorst() {
    if (!cur || !cur.order.length) return;
    cur.pos = (cur.pos + 1) % cur.order.length;
    var i = cur.order[cur.pos], w = cur.px.expected.width;
    var x = i % w, y = (i - x) / w;
    showPixel(x, y);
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
    if (target) location.hash = 'r=' + target.n;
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
    bindList();
    apply();
    document.addEventListener('keydown', onKey);
    window.addEventListener('hashchange', route);
    $('panel').addEventListener('click', function (ev) { if (ev.target === $('panel')) closePanel(true); });
    route();
    G.startMs = performance.now() - t0;
    document.body.setAttribute('data-ready', 'true');
  };
  G.apply = apply;
  G.showPixel = showPixel;
}());
