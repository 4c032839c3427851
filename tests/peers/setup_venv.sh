#!/usr/bin/env bash
# Creates (or reuses) the Python venv holding the independent peers used by
# re-gait's cross-checks: Pinocchio, MuJoCo, Cyclone DDS, rosbags, cmaes, numpy.
#
#   tests/peers/setup_venv.sh            -> venv at <repo root>/.venv
#   RE_GAIT_VENV=/some/dir tests/peers/setup_venv.sh
#   RE_GAIT_BASE_PYTHON=python3.11 ...        -> interpreter used to create the venv
#
# Idempotent: the pinned requirements are installed only when the stamp file
# in the venv does not hold the sha256 of requirements.txt (and the Python
# version). Progress goes to stderr; the last line of stdout is the venv's
# python, so callers can do  PY="$(tests/peers/setup_venv.sh | tail -n1)".
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo_root="$(cd "$here/../.." && pwd)"
req="$here/requirements.txt"
venv="${RE_GAIT_VENV:-$repo_root/.venv}"
base_python="${RE_GAIT_BASE_PYTHON:-python3}"

log() { printf 'setup_venv: %s\n' "$*" >&2; }
# shellcheck source=tests/peers/apt.sh
. "$(dirname "${BASH_SOURCE[0]}")/apt.sh"

[[ -f "$req" ]] || { log "missing $req"; exit 1; }
command -v "$base_python" >/dev/null || { log "no $base_python on PATH"; exit 1; }

# `python3 -m venv` needs ensurepip, which Debian's python3 ships separately.
if ! "$base_python" -c 'import venv, ensurepip' >/dev/null 2>&1; then
    pyver="$("$base_python" -c 'import sys; print("%d.%d" % sys.version_info[:2])')"
    # python3-venv covers Debian's default python3; python3.X-venv a versioned one.
    # (This helps only a Debian interpreter: a pyenv/custom build carries its own.)
    apt_install "$base_python lacks venv/ensurepip support" python3-venv \
        || apt-get install -y --no-install-recommends "python${pyver}-venv" >&2
    "$base_python" -c 'import venv, ensurepip' \
        || { log "still no ensurepip in $base_python"; exit 1; }
fi

mkdir -p "$venv"
# Serialise concurrent runs (parallel tests, two engineers) on the same venv.
if command -v flock >/dev/null; then
    # Lock the directory itself: `venv --clear` empties it but keeps its inode.
    exec 9<"$venv"
    flock 9
fi

py="$venv/bin/python"
stamp="$venv/.re_gait_requirements.sha256"
want="$(sha256sum "$req" | cut -d' ' -f1) $("$base_python" -c 'import sys; print(sys.version.split()[0])')"

# A venv whose interpreter no longer runs (base Python moved or upgraded) is rebuilt.
if [[ -e "$py" ]] && ! "$py" -c 'import sys' >/dev/null 2>&1; then
    log "venv at $venv is broken; recreating it"
    rm -f "$stamp"
    "$base_python" -m venv --clear "$venv" >&2
fi

if [[ -f "$stamp" && "$(cat "$stamp")" == "$want" && -x "$py" ]]; then
    log "up to date: $venv"
else
    start=$(date +%s)
    if [[ ! -x "$py" ]]; then
        log "creating venv at $venv"
        "$base_python" -m venv "$venv" >&2
    fi
    rm -f "$stamp"
    log "installing pinned requirements"
    "$py" -m pip install --disable-pip-version-check --no-input --quiet \
        --requirement "$req" >&2
    printf '%s\n' "$want" >"$stamp"
    log "installed in $(( $(date +%s) - start )) s"
fi

# Always verify: a cheap import of every peer catches a half-broken venv.
"$py" -c "import pinocchio, mujoco, cyclonedds, rosbags, cmaes, numpy" >&2 \
    || { rm -f "$stamp"; log "import check failed in $venv"; exit 1; }
"$py" - >&2 <<'PYEOF'
import importlib.metadata as md
print("setup_venv: " + ", ".join(
    f"{d}=={md.version(d)}" for d in
    ("pin", "mujoco", "cyclonedds", "rosbags", "cmaes", "numpy")))
PYEOF

printf '%s\n' "$py"
