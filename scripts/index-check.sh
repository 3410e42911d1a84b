#!/usr/bin/env bash
# A study's index.html as a user sees it, in a real browser: `gearsim plot
# study` on a study directory (default: the default study's members.csv and
# summary.csv kept in docs/figures/study/data), then Debian's chromium,
# headless, at a laptop's 1366x768:
#   - takes a screenshot of the first screen (index-1366x768.png);
#   - fails on a page error: an image that does not load, a script error, a
#     page or a table wider than the window (horizontal scrolling).
#
#   scripts/index-check.sh [PATH/TO/gearsim] [STUDY_DIR] [OUT_DIR]
#
# Without a binary it builds one (cargo build --release); OUT_DIR (default:
# a temporary directory) gets the plots, index.html and the screenshot.
# Installs chromium when missing (as root, Debian 12). CI (.ci/run) runs it
# after cargo test.
set -euo pipefail
# the arguments as given, from the caller's directory
GEARSIM=${1:+$(realpath "$1")}
STUDY=$(realpath "${2:-$(dirname "$0")/../docs/figures/study/data}")
OUT=${3:+$(realpath -m "$3")}
cd "$(dirname "$0")/.."
ROOT=$PWD
# the page's heading names the study as given here: relative to the repository
STUDY=$(realpath --relative-to="$ROOT" "$STUDY")
WIDTH=1366
HEIGHT=768

say() { echo "index-check: $*"; }
fail() {
    echo "FAIL: index-check: $*" >&2
    exit 1
}

if ! command -v chromium >/dev/null; then
    [ "$(id -u)" = 0 ] || fail "chromium is missing; install it (apt-get install -y chromium) or run as root"
    say "installing chromium"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq chromium >/dev/null
fi

if [ -z "$GEARSIM" ]; then
    cargo build --release --quiet
    GEARSIM=$ROOT/target/release/gearsim
fi
if [ -n "$OUT" ]; then
    mkdir -p "$OUT"
else
    OUT=$(mktemp -d)
    trap 'rm -rf "$OUT"' EXIT
fi

say "plotting $STUDY into $OUT/plots"
"$GEARSIM" plot study "$STUDY" --out "$OUT/plots" --unverified >/dev/null 2>"$OUT/plot.log" || {
    cat "$OUT/plot.log" >&2
    fail "gearsim plot study failed"
}
INDEX=$OUT/plots/index.html
[ -s "$INDEX" ] || fail "no $INDEX"

# A copy of the page with a check in its head, next to it (the same
# relative image links): it records failed loads and script errors as they
# happen, and after the load event the images that did not decode and the
# widths of the page and of every table against the window's.
CHECK=$OUT/plots/index-check.html
python3 - "$INDEX" "$CHECK" <<'EOF'
import sys
page = open(sys.argv[1], encoding="utf-8").read()
script = """<script>
window.__errors = [];
window.addEventListener('error', function (e) {
  var t = e.target;
  if (t && t.tagName) { __errors.push('cannot load ' + t.tagName.toLowerCase() + ' ' + (t.getAttribute('src') || t.getAttribute('href'))); }
  else { __errors.push('script error: ' + e.message); }
}, true);
window.addEventListener('load', function () {
  var v = window.innerWidth, imgs = document.images, shown = 0;
  for (var i = 0; i < imgs.length; i++) {
    if (imgs[i].complete && imgs[i].naturalWidth > 0) { shown++; }
    else { __errors.push('image not shown: ' + imgs[i].getAttribute('src')); }
  }
  var w = document.documentElement.scrollWidth;
  if (w > v) { __errors.push('the page is ' + w + ' px wide, wider than the ' + v + ' px window'); }
  var tables = document.querySelectorAll('table');
  for (var k = 0; k < tables.length; k++) {
    var r = tables[k].getBoundingClientRect();
    if (r.right > v) { __errors.push('table ' + (k + 1) + ' ends at ' + Math.round(r.right) + ' px, past the ' + v + ' px window'); }
  }
  var out = document.createElement('pre');
  out.id = 'gearsim-check';
  out.textContent = JSON.stringify({ images: imgs.length, shown: shown, tables: tables.length, page_width: w, window_width: v, errors: __errors });
  document.body.appendChild(out);
});
</script>
"""
if "<head>" not in page:
    sys.exit("index.html has no <head>")
open(sys.argv[2], "w", encoding="utf-8").write(page.replace("<head>", "<head>\n" + script, 1))
EOF

BROWSER=(chromium --headless --no-sandbox --disable-gpu --hide-scrollbars
    --allow-file-access-from-files --window-size=$WIDTH,$HEIGHT --virtual-time-budget=20000)
say "rendering in $(chromium --version 2>/dev/null | head -1) at ${WIDTH}x$HEIGHT"
"${BROWSER[@]}" --dump-dom "file://$CHECK" >"$OUT/dom.html" 2>"$OUT/chromium.log" ||
    fail "chromium failed: $(tail -5 "$OUT/chromium.log")"
"${BROWSER[@]}" --screenshot="$OUT/index-1366x768.png" "file://$INDEX" >/dev/null 2>>"$OUT/chromium.log" ||
    fail "chromium's screenshot failed: $(tail -5 "$OUT/chromium.log")"
[ -s "$OUT/index-1366x768.png" ] || fail "no screenshot"
rm -f "$CHECK"

python3 - "$OUT/dom.html" <<'EOF'
import html, json, re, sys
dom = open(sys.argv[1], encoding="utf-8").read()
m = re.search(r'<pre id="gearsim-check">(.*?)</pre>', dom, re.S)
if not m:
    sys.exit("FAIL: index-check: the page's check did not run (no load event?)")
r = json.loads(html.unescape(m.group(1)))
print(f"index-check: {r['shown']} of {r['images']} images shown, {r['tables']} tables, "
      f"page {r['page_width']} px wide in a {r['window_width']} px window")
if r["images"] == 0:
    r["errors"].append("the page shows no image")
for e in r["errors"]:
    print(f"FAIL: index-check: {e}", file=sys.stderr)
sys.exit(1 if r["errors"] else 0)
EOF
echo "PASS: index-check: $INDEX renders without page errors; screenshot $OUT/index-1366x768.png"
