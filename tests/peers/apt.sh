# Sourced by the setup scripts: install Debian packages when a tool they need is missing.
#
#   apt_install WHY PACKAGE...   installs the packages with apt-get (as root), or exits 1 saying
#                                 WHY they were needed when it cannot.
# The caller defines log().

apt_install() {
    local why="$1"
    shift
    log "$why: installing $* with apt-get"
    if [[ $(id -u) -ne 0 ]] || ! command -v apt-get >/dev/null; then
        log "cannot install $* (need root and apt-get)"
        exit 1
    fi
    export DEBIAN_FRONTEND=noninteractive
    apt-get update >&2
    apt-get install -y --no-install-recommends "$@" >&2
}
