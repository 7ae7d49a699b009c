#!/usr/bin/env bash
# Install what the project needs on Debian 12, from Debian's own packages.
# Idempotent: checks dpkg first and returns in well under a second when all is there.
set -euo pipefail
PKGS="yade python3-numpy python3-scipy python3-pandas python3-pytest python3-matplotlib \
python3-sympy python3-mpmath python3-numba python3-ase python3-nbclient python3-nbformat python3-ipykernel python3-mpi4py openmpi-bin"
missing=""
for p in $PKGS; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
if [ -z "$missing" ]; then
  exit 0
fi
echo "setup: installing:$missing"
if [ "$(id -u)" != 0 ]; then
  echo "setup: need root to apt-get install:$missing" >&2
  exit 1
fi
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y -qq --no-install-recommends $missing
