#!/bin/sh
# Opens the reports of three small runs (the quickstart, a sweep, a calibration) in
# headless Chromium, as a user's browser would: every image on each page must have loaded
# and decoded (a bad data: URI shows as a broken image) and the browser must have logged
# nothing to the console (the pages' only script is the 3-D view, so any message is a
# failure: a refused resource, a bad URI); the quickstart's interactive 3-D view (WebGL)
# must have drawn the bed on its canvas. Skipped (77) where Chromium is missing.
# usage: report_browser.sh POWDERBED_BINARY SOURCE_DIR
set -eu
bin=$1
src=$2
browser=$(command -v chromium || command -v chromium-browser || true)
if [ -z "$browser" ]; then
  echo "SKIP: no chromium (apt-get install --no-install-recommends chromium; scripts/test.sh does)"
  exit 77
fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$bin" run "$src/pipelines/quickstart.yaml" --out "$work/quick" --log-level warn
"$bin" run "$src/tests/data/mpi_sweep.yaml" --out "$work/sweep" --log-level warn
"$bin" run "$src/tests/data/mpi_calibration.yaml" --out "$work/cal" --log-level warn

# The probe, added to a copy of each page beside it (so that its links resolve the same):
# after the load event it writes how many images there are and which did not decode.
cat > "$work/probe.html" <<'PROBE'
<script>
window.addEventListener('load', function () {
  var bad = [], imgs = document.images;
  for (var i = 0; i < imgs.length; ++i)
    if (!(imgs[i].complete && imgs[i].naturalWidth > 0)) bad.push(imgs[i].alt);
  var d = document.createElement('pre');
  // The 3-D view, where the page has one: the share of its pixels that are not the
  // white background (its context keeps the drawing buffer).
  var drawn = -1, cv = document.getElementById('pb3d');
  if (cv) {
    var gl = cv.getContext('webgl'), px = new Uint8Array(4 * cv.width * cv.height);
    drawn = 0;
    if (gl) {
      gl.readPixels(0, 0, cv.width, cv.height, gl.RGBA, gl.UNSIGNED_BYTE, px);
      for (var k = 0; k < px.length; k += 4)
        if (px[k] < 250 || px[k + 1] < 250 || px[k + 2] < 250) ++drawn;
      drawn = Math.round(1000 * drawn / (cv.width * cv.height));
    }
  }
  d.textContent = 'PROBE-RESULT ' + imgs.length + ' ' + bad.length + ' ' + drawn + ' ' +
      bad.join(' ');
  document.body.appendChild(d);
});
</script>
PROBE
fail=0
for page in quick/report.html sweep/report.html sweep/case_000/report.html cal/report.html; do
  dir=$(dirname "$work/$page")
  probe="$dir/probe_report.html"
  awk -v f="$work/probe.html" '/<\/body>/ { while ((getline l < f) > 0) print l; close(f) } { print }' \
    "$work/$page" > "$probe"
  expected=$(grep -o '<img ' "$work/$page" | wc -l)
  # Software WebGL (SwiftShader): there is no GPU, and the pages are the test's own.
  timeout 120 "$browser" --headless --no-sandbox --disable-gpu --enable-unsafe-swiftshader \
    --virtual-time-budget=10000 \
    --user-data-dir="$work/profile" --enable-logging=stderr --v=0 \
    --dump-dom "file://$probe" > "$work/dom.html" 2> "$work/browser.log" || true
  result=$(grep -o 'PROBE-RESULT [^<]*' "$work/dom.html" | tail -n 1 || true)
  if [ -z "$result" ]; then
    echo "FAIL $page: the page did not load in $browser"; tail -n 5 "$work/browser.log"; fail=1
    continue
  fi
  set -- $result
  if [ "$2" != "$expected" ] || [ "$3" != 0 ]; then
    echo "FAIL $page: $2 of $expected images seen, $3 broken: $*"; fail=1
  fi
  # The quickstart's report has the 3-D view: at least 0.5 % of its canvas drawn (a view
  # that draws nothing gives 0; the quickstart's layer, a strip 3 mm long and 0.2 mm
  # wide seen whole, covers 18 per mille, its 0.6 mm bed before 2026-12-16 covered 120).
  if [ "$page" = quick/report.html ] && [ "$4" -lt 5 ]; then
    echo "FAIL $page: the 3-D view drew on $4 per mille of its canvas"; fail=1
  fi
  # (The driver's note that the probe's own readPixels stalls the pipeline is no fault.)
  grep 'CONSOLE' "$work/browser.log" | grep -v 'GPU stall due to ReadPixels' > "$work/console.log" || true
  if [ -s "$work/console.log" ]; then
    echo "FAIL $page: console messages:"; head -n 5 "$work/console.log"; fail=1
  fi
  [ "$fail" = 0 ] && echo "ok $page: $2 images, all decoded, 3-D view $4 per mille drawn (-1: none), no console message"
done
exit $fail
