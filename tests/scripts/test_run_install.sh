#!/usr/bin/env bash
# scripts/run's install step, with dpkg-query, apt-get and sudo replaced by fakes on PATH: a known conflict is
# one line before apt runs; any other apt failure shows apt's last lines and the package list.
set -uo pipefail
src=${1:?usage: test_run_install.sh SOURCE_DIR}
fake=$(mktemp -d)
trap 'rm -rf "$fake"' EXIT
cat >"$fake/dpkg-query" <<'FAKE'
#!/usr/bin/env bash
pkg="${!#}"
for p in $FAKE_INSTALLED; do [ "$p" = "$pkg" ] && { printf 'install ok installed'; exit 0; }; done
exit 1
FAKE
cat >"$fake/apt-get" <<'FAKE'
#!/usr/bin/env bash
echo "$*" >>"$FAKE_LOG"
if [ -n "${FAKE_APT_FAIL:-}" ] && [ "$1" = install ]; then
  echo "Reading package lists..."
  echo "E: Unable to correct problems, you have held broken packages."
  exit 100
fi
exit 0
FAKE
printf '#!/usr/bin/env bash\nexec "$@"\n' >"$fake/sudo"
chmod +x "$fake"/*
fail=0
check() {  # check NAME CONDITION...
  local name=$1; shift
  if "$@"; then echo "ok   $name"; else echo "FAIL $name"; fail=1; fi
}

# 1. python3-paraview installed, the VTK packages missing: one line, apt never called.
export FAKE_LOG="$fake/apt.log" FAKE_INSTALLED="python3-paraview cmake"
out=$(PATH="$fake:$PATH" bash "$src/scripts/run" --no-job --build "$fake/build" 2>&1); code=$?
check "conflict exits 1" [ "$code" -eq 1 ]
check "conflict is one line" [ "$(printf '%s\n' "$out" | wc -l)" -eq 1 ]
check "conflict names both packages and the way out" \
  grep -q "python3-paraview is installed and conflicts with python3-vtk9, which libvtk9-dev needs: remove it" <<<"$out"
check "apt not called" [ ! -e "$FAKE_LOG" ]
echo "$out"

# 2. Any other apt failure: its last lines and the list it tried.
export FAKE_INSTALLED="cmake" FAKE_APT_FAIL=1
out=$(PATH="$fake:$PATH" bash "$src/scripts/run" --no-job --build "$fake/build" 2>&1); code=$?
check "apt failure exits 1" [ "$code" -eq 1 ]
check "apt failure names the package list" grep -q "apt-get failed; it was installing: ninja-build .*libvtk9-dev" <<<"$out"
check "apt failure shows apt's own lines" grep -q "apt: E: Unable to correct problems" <<<"$out"
check "nothing was built" [ ! -e "$fake/build" ]
echo "$out"
exit $fail
