#!/usr/bin/env bash
# The installed ehvalve-sim draws its plots with the plot_report.py installed beside it
# (share/ehvalve), found relative to its executable. The prefix is copied elsewhere first, so the
# binary runs neither from the build tree nor from the prefix it was installed to.
# usage: installed_plot_script.sh PREFIX   (PREFIX written by cmake --install, left unchanged)
set -euo pipefail
source_dir=$(cd "$(dirname "$0")/../.." && pwd)
prefix=$1
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cp -a "$prefix" "$work/moved"
sim="$work/moved/bin/ehvalve-sim"
script="$work/moved/share/ehvalve/plot_report.py"
fail() {
  echo "installed_plot_script: $*" >&2
  exit 1
}

cmp -s "$script" "$source_dir/examples/plot_report.py" || fail "$script is not examples/plot_report.py"
help=$("$sim" report --help)
grep -qF -- "default $script " <<<"$help" || fail "report --help does not name $script: $(grep -F -- --plot-script <<<"$help")"

# A small report: the plots are drawn by the installed script (or it reports matplotlib missing,
# exit 3, which only the script gives and the tool reports with exit 1; a missing script makes
# python exit 2).
status=0
out=$("$sim" report --out "$work/report" --points 2 --jobs 2 2>"$work/stderr") || status=$?
if [[ $status -eq 0 ]]; then
  plots=$(grep '^plots:' <<<"$out") || fail "no plots line in: $out"
  [[ $plots == "plots: $work/report/plots" ]] || fail "$plots"
else
  [[ $status -eq 1 ]] && grep -qF "numpy or matplotlib is missing" "$work/stderr" ||
    fail "the report exits with $status: $(cat "$work/stderr")"
fi

# Without the installed script the help and the run say so, and the data are still written.
rm "$script"
grep -qF -- "default none ($script is missing)" <<<"$("$sim" report --help)" ||
  fail "report --help does not say that $script is missing"
status=0
"$sim" report --out "$work/report2" --points 2 --jobs 2 >/dev/null 2>"$work/stderr" || status=$?
[[ $status -eq 1 ]] || fail "the run without the script exits with $status, not 1"
grep -qF "ehvalve-sim: plots not drawn, no plotting script ($script is missing; give --plot-script FILE)" "$work/stderr" ||
  fail "the run without the script does not say so: $(cat "$work/stderr")"
test -f "$work/report2/report.json" || fail "no report.json without the script"
echo "installed_plot_script: the installed ehvalve-sim plots with $prefix/share/ehvalve/plot_report.py (moved prefix)"
