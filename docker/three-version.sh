#!/bin/sh
# Prints "version=... integrity=..." of the three.js to put in the image: the version and the
# integrity that package-lock.json records, else the version package.json names, else $1.
# POSIX sh + awk + sed (no node needed). Used by docker/Dockerfile (the "web" stage).
v='' i=''
if [ -f package-lock.json ]; then
  eval "$(awk '/"node_modules\/three": *\{/ { f = 1; next }
               f && /"version"/ { gsub(/[",]/, "", $2); print "v=\047" $2 "\047" }
               f && /"integrity"/ { gsub(/[",]/, "", $2); print "i=\047" $2 "\047" }
               f && /\}/ { exit }' package-lock.json)"
fi
if [ -z "$v" ] && [ -f package.json ]; then
  v=$(sed -n 's/.*"three" *: *"[~^=v]*\([0-9][0-9a-z.-]*\)".*/\1/p' package.json | head -n 1)
fi
[ -n "$v" ] || v=$1
case $v in *[!0-9a-z.-]*|'') echo "three-version.sh: bad version '$v'" >&2; exit 1 ;; esac
echo "version=$v integrity=$i"
