#!/usr/bin/env sh
# Prints the path of a Python >= 3.12 interpreter that really runs, or explains and fails.
# pyenv shims named python3.12 exist on some machines but fail unless that version is selected,
# so every candidate is executed, not just looked up.
check() {
    "$1" -c 'import sys; sys.exit(0 if sys.version_info >= (3, 12) else 1)' >/dev/null 2>&1
}
for candidate in "${PYTHON:-}" python3.12 python3.13 python3; do
    [ -n "$candidate" ] || continue
    if check "$candidate"; then command -v "$candidate"; exit 0; fi
done
if command -v pyenv >/dev/null 2>&1; then
    for candidate in "$(pyenv root)"/versions/3.1[2-9]*/bin/python3; do
        if [ -x "$candidate" ] && check "$candidate"; then echo "$candidate"; exit 0; fi
    done
fi
echo "error: no Python >= 3.12 found (tried \$PYTHON, python3.12, python3.13, python3, pyenv versions)." >&2
echo "Install Python 3.12 or newer, or run 'make PYTHON=/path/to/python3.12 ...'." >&2
exit 1
