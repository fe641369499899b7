#!/usr/bin/env bash
# The package as its users get it (issue 22): build the sdist and the wheel, check their metadata,
# install the wheel into a fresh venv of each given Python, and from an empty folder outside the
# checkout, with no environment variable of ours (env -i: PATH and a fresh HOME only), run what a
# new user runs: --version, --help, init, validate, run (the main job and the NAS flight),
# campaign, report --setting flight --seeds 1. The main job must print the README's metrics and
# the flight the same metrics on every Python (to 1e-9: same_metrics.py). Exits non-zero at the first failure.
#
#   tests/wheel/smoke.sh [PYTHON ...]      # default: python3; .ci/run passes every CPython >= 3.11 it finds
#
# The working folder holds modules named like the standard library's (types.py, json.py,
# socket.py, multiprocessing.py) that exit when imported: a Python process of ours that put its
# own folder or the cwd on sys.path would import them and fail (probe, build worker, campaign
# sandbox, isolated-FMU worker, report runs: all run with -P). The FMUs land in the fresh HOME's
# cache (~/.cache/uavcosim/fmus/KEY/), and a second folder must find them without building.
# Everything happens under one temporary folder (SMOKE_KEEP=1 keeps it), beside the checkout.
set -euo pipefail
repo=$(cd "$(dirname "$0")/../.." && pwd)
pythons=("$@")
[ ${#pythons[@]} -gt 0 ] || pythons=(python3)
tmp=$(mktemp -d "${TMPDIR:-/tmp}/uavcosim-wheel.XXXXXX")
[ "${SMOKE_KEEP:-}" = 1 ] && echo "smoke: keeping $tmp" || trap 'rm -rf "$tmp"' EXIT

fail() { echo "smoke: FAILED: $*" >&2; exit 1; }
step() { echo "smoke: $*"; }

# ---- build: the sdist from the checkout, the wheel from the sdist (python -m build's way: what the sdist
# lacks, the wheel lacks); in the checkout it leaves only uavcosim.egg-info/ (ignored by git)
step "building sdist and wheel from $repo"
python3 -m venv "$tmp/tools"
"$tmp/tools/bin/pip" install -q build twine >"$tmp/tools.log" 2>&1 || { tail -20 "$tmp/tools.log"; fail "pip install build twine"; }
"$tmp/tools/bin/python" -m build --outdir "$tmp/dist" "$repo" >"$tmp/build.log" 2>&1 || { tail -30 "$tmp/build.log"; fail "python -m build"; }
wheel=$(ls "$tmp"/dist/uavcosim-*.whl)
ls "$tmp"/dist/uavcosim-*.tar.gz >/dev/null || fail "no sdist in $tmp/dist"
"$tmp/tools/bin/twine" check --strict "$tmp"/dist/* || fail "twine check"
version=$(sed -n 's/^version = "\(.*\)"/\1/p' "$repo/pyproject.toml")
unzip -p "$wheel" "uavcosim-$version.dist-info/METADATA" | grep -q '^License-File: LICENSE' || fail "the wheel's metadata names no license file"

# The metrics lines the README quotes for the main job: the wheel must print the same, on every Python.
quoted=$(awk '/^Its summary ends with these metrics/{f=1; next} f && /^      /{print; got=1; next} got{exit}' "$repo/README.md" | sed 's/^ *//')
[ -n "$quoted" ] || fail "README.md quotes no metrics lines"

for py in "${pythons[@]}"; do
    pyver=$("$py" -c 'import sys; print(f"{sys.version_info.major}.{sys.version_info.minor}")') || fail "$py does not run"
    step "Python $pyver ($py): installing $(basename "$wheel") into a fresh venv"
    base="$tmp/py$pyver"
    mkdir -p "$base/home" "$base/work" "$base/elsewhere"
    "$py" -m venv "$base/venv"
    "$base/venv/bin/pip" install -q "$wheel" >"$base/pip.log" 2>&1 || { tail -20 "$base/pip.log"; fail "pip install the wheel on $pyver"; }
    user() { (cd "$1" && shift && env -i PATH="$base/venv/bin:/usr/bin:/bin" HOME="$base/home" "$@"); }
    for m in types json socket multiprocessing; do
        echo "raise SystemExit('smoke: ./$m.py was imported from the working folder (a script of ours ran with its folder or the cwd on sys.path)')" >"$base/work/$m.py"
    done

    [ "$(user "$base/work" uavcosim --version)" = "uavcosim $version" ] || fail "uavcosim --version is not 'uavcosim $version'"
    user "$base/work" uavcosim --help | grep -q "uavcosim init" || fail "uavcosim --help does not say how to start"
    user "$base/work" uavcosim init . >/dev/null || fail "uavcosim init ."
    [ -f "$base/work/scenarios/paper/nas_nominal.toml" ] || fail "init wrote no scenarios/paper/nas_nominal.toml"

    step "Python $pyver: validate, the main job, the NAS flight"
    user "$base/work" uavcosim validate scenarios/paper/nas_nominal.toml >"$base/validate.log" 2>&1 || { cat "$base/validate.log"; fail "validate"; }
    user "$base/work" uavcosim run scenarios/paper/nas_nominal.toml >"$base/main.log" 2>&1 || { tail -30 "$base/main.log"; fail "the main job"; }
    missing=$(while IFS= read -r line; do grep -qF -- "$line" "$base/main.log" || echo "$line"; done <<<"$quoted")
    [ -z "$missing" ] || fail "the main job on $pyver does not print the README's metrics:"$'\n'"$missing"
    out=$(sed -n 's/^output *//p' "$base/main.log")
    ls "$base/work/$out"/*.png >/dev/null || fail "the main job wrote no plot into '$out'"
    user "$base/work" uavcosim run scenarios/flight/nas_nominal.toml --out results/flight >"$base/flight.log" 2>&1 || { tail -30 "$base/flight.log"; fail "the NAS flight"; }
    grep -q '"status": "complete"' "$base/work/results/flight/metrics.json" || fail "the NAS flight did not complete"
    # the same flight metrics on every Python, to 1e-9 relative (the first Python's are the reference)
    reference=${reference:-$base/work/results/flight/metrics.json}
    "$base/venv/bin/python" -I "$repo/tests/wheel/same_metrics.py" "$reference" "$base/work/results/flight/metrics.json" >"$base/same.log" \
        || fail "the NAS flight's metrics on $pyver differ from the first Python's:"$'\n'"$(cat "$base/same.log")"

    fmus=$(ls -d "$base"/home/.cache/uavcosim/fmus/*/ 2>/dev/null)
    [ "$(echo "$fmus" | wc -l)" = 1 ] && [ -f "${fmus}MotorMixer.fmu" ] || fail "the FMUs are not in one folder of the user cache: ${fmus:-none}"
    user "$base/elsewhere" uavcosim validate "$base/work/scenarios/flight/nas_nominal.toml" >"$base/again.log" 2>&1 || { cat "$base/again.log"; fail "validate from another folder"; }
    ! grep -q "^built " "$base/again.log" || fail "another folder rebuilt the cached FMUs: $(grep '^built ' "$base/again.log")"

    step "Python $pyver: a campaign, the flight report at --seeds 1"
    cat >"$base/work/scenarios/campaigns/smoke.toml" <<'EOF'
name = "smoke"
scenarios = ["../flight/nas_nominal.toml"]
stop_time = 2.0
[grid]
"sensors.seed" = [1, 2]
EOF
    user "$base/work" uavcosim campaign scenarios/campaigns/smoke.toml --workers 2 --out results/smoke >"$base/campaign.log" 2>&1 || { tail -30 "$base/campaign.log"; fail "campaign"; }
    grep -q "runs       2: 2 complete" "$base/campaign.log" || { tail -10 "$base/campaign.log"; fail "the campaign's two runs did not complete"; }
    [ -f "$base/work/results/smoke/runs.parquet" ] || fail "the campaign wrote no runs.parquet"
    user "$base/work" uavcosim report --setting flight --seeds 1 --out results/report >"$base/report.log" 2>&1 || { tail -30 "$base/report.log"; fail "report --setting flight --seeds 1"; }
    [ -f "$base/work/results/report/flight/report.md" ] || fail "the flight report wrote no report.md"
    step "Python $pyver: passed"
done
step "passed on ${#pythons[@]} Python(s)"
