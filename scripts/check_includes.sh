#!/usr/bin/env bash
# The layering rule of docs/architecture.md, checked on the quoted includes of a source tree:
#   - firmware/, hal/, safety/, corrections/, kinematics/ (the loop libraries) include nothing of host-sim/;
#   - kinematics/ includes only kinematics/; corrections/ only corrections/ and kinematics/;
#   - textio/ (the bounded text check over a buffer, below every layer) includes nothing of this tree,
#     and every loop library may include it;
#   - mcu/board/ (the Cortex-M7 board support) includes the loop libraries and itself, not host-sim/.
# Usage: scripts/check_includes.sh [ROOT]   (default: the repository). Prints one line per forbidden
# include, FILE:LINE: the include and the rule it breaks; exit 1 if there is any, 0 otherwise.
set -u
root=${1:-.}
cd "$root" || { echo "check_includes: no directory '$root'" >&2; exit 2; }
status=0
# allowed DIR: the top-level folders DIR may include from (besides system headers).
allowed() {
  case $1 in
    textio) echo "textio" ;;
    kinematics) echo "kinematics textio" ;;
    corrections) echo "corrections kinematics textio" ;;
    safety|hal|firmware) echo "firmware hal safety corrections kinematics textio" ;;
    mcu/board) echo "mcu firmware hal safety corrections kinematics textio" ;;
  esac
}
for dir in firmware hal safety corrections kinematics textio mcu/board; do
  [ -d "$dir" ] || continue
  ok_dirs=$(allowed "$dir")
  while IFS= read -r hit; do
    [ -n "$hit" ] || continue
    file=${hit%%:*}; rest=${hit#*:}; line=${rest%%:*}; text=${rest#*:}
    inc=$(sed -E 's/^[[:space:]]*#[[:space:]]*include[[:space:]]*"([^"]+)".*/\1/' <<<"$text")
    top=${inc%%/*}
    [ "$top" = "$inc" ] && continue  # no folder: a file next to it or a system header in quotes
    if ! grep -qw -- "$top" <<<"$ok_dirs"; then
      echo "$file:$line: $dir/ may not include \"$inc\" (allowed: $ok_dirs)"
      status=1
    fi
  done < <(grep -rnE '^[[:space:]]*#[[:space:]]*include[[:space:]]*"' --include='*.cpp' --include='*.hpp' --include='*.h' "$dir" 2>/dev/null)
done
exit $status
