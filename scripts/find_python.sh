#!/bin/sh
# Print the path of a working interpreter for NAME (python3.12, /usr/bin/python3, ...), or
# nothing. A pyenv shim for a version that is installed but not selected ("pyenv: python3.13:
# command not found") is resolved to that version's own binary.
name=${1:?usage: find_python.sh NAME}
if "$name" -c '' >/dev/null 2>&1; then command -v "$name"; exit 0; fi
version=${name##*python}
case "$version" in
  3.[0-9]*)
    if command -v pyenv >/dev/null 2>&1; then
      for dir in "$(pyenv root)"/versions/"$version".*; do
        [ -x "$dir/bin/$name" ] && "$dir/bin/$name" -c '' >/dev/null 2>&1 && found="$dir/bin/$name"
      done
      [ -n "${found:-}" ] && echo "$found"
    fi ;;
esac
exit 0
