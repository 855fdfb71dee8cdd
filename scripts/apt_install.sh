# Sourced by setup.sh and setup_python.sh: apt_install TAG PACKAGE... installs the given Debian
# packages (through sudo when not root), quietly, saying which under the caller's [TAG].
apt_install() {
  local tag="$1"; shift
  echo "[$tag] installing: $*"
  local SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "$@" >/dev/null
}
