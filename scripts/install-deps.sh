#!/bin/sh
# Installs the Debian packages folia needs that are missing.  Idempotent; prints
# nothing when everything is already there.  Needs root (or sudo) only to install.
# petsc-dev / slepc-dev (with OpenMPI; openmpi-bin for mpirun, binutils for readelf in the
# tests) are for the tissue stage; a build without them
# is `meson setup -Dtissue=disabled`.  libopenmpi-dev and openmpi-bin also run the clones
# over MPI ranks (`mpirun -np N folia run`, doc/cluster.md); `-Dmpi=disabled` does without.
set -eu
PACKAGES="meson ninja-build gcc pkg-config libgsl-dev liblapacke-dev libopenblas-openmp-dev \
libhdf5-dev libinih-dev libcriterion-dev python3-h5py python3-matplotlib python3-numpy \
python3-meshio hdf5-tools clang libclang-rt-14-dev petsc-dev slepc-dev libopenmpi-dev openmpi-bin binutils"
missing=""
for p in $PACKAGES; do
    status=$(dpkg-query -W -f='${Status}' "$p" 2>/dev/null || true)
    case "$status" in
        *"install ok installed"*) ;;
        *) missing="$missing $p" ;;
    esac
done
[ -z "$missing" ] && exit 0
echo "installing:$missing" >&2
SUDO=""
[ "$(id -u)" -ne 0 ] && SUDO="sudo"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq >/dev/null
# shellcheck disable=SC2086
$SUDO apt-get install -y -qq --no-install-recommends $missing >/dev/null
