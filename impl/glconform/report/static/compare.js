/* glconform comparison page: filter the change rows by scene id (text only; no network). */
(function () {
  'use strict';
  var input = document.getElementById('c-search'), count = document.getElementById('c-count');
  var rows = Array.prototype.slice.call(document.querySelectorAll('tr.change'));
  function apply() {
    var q = input.value.trim().toLowerCase(), n = 0;
    rows.forEach(function (tr) {
      var hit = !q || tr.getAttribute('data-id').toLowerCase().indexOf(q) >= 0;
      tr.hidden = !hit;
      if (hit) n++;
    });
    count.textContent = 'showing ' + n + ' of ' + rows.length + ' changes';
  }
  input.addEventListener('input', apply);
  apply();
}());
