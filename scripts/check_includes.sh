#!/usr/bin/env bash
# The layering rule of docs/architecture.md, checked on the quoted includes of a source tree:
#   - firmware/, hal/, safety/, corrections/, kinematics/ (the loop libraries) include nothing of host-sim/;
#   - kinematics/ includes only kinematics/; corrections/ only corrections/ and kinematics/;
#   - textio/ (the bounded text check over a buffer, below every layer) includes nothing of this tree,
#     and every loop library may include it;
#   - the HPC shares no ACU code (docs/safety.md, "Independence"): safety/hpc.* include only kinematics/,
#     textio/, safety/hpc.hpp, hal/can.hpp and hal/encoder.hpp; firmware/main_hexhpc.cpp those, hal/,
#     firmware/alloc_trap.hpp, firmware/event_log.hpp, firmware/rt_thread.hpp (thread placement) and
#     firmware/mount_keys.hpp (the configuration parser it shares with hexacu); that parser
#     (firmware/mount_keys.hpp, firmware/mount_config.cpp) only kinematics/, textio/, hal/ and itself.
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
hpc_allowed() {
  case $1 in
    safety/hpc.*) [[ $2 == kinematics/* || $2 == textio/* || $2 == safety/hpc.hpp || $2 == hal/can.hpp || $2 == hal/encoder.hpp ]] ;;
    firmware/mount_keys.hpp|firmware/mount_config.cpp) [[ $2 == kinematics/* || $2 == textio/* || $2 == hal/* || $2 == firmware/mount_keys.hpp ]] ;;
    *) [[ $2 == kinematics/* || $2 == textio/* || $2 == safety/hpc.hpp || $2 == hal/* || $2 == firmware/alloc_trap.hpp ||
          $2 == firmware/event_log.hpp || $2 == firmware/rt_thread.hpp || $2 == firmware/mount_keys.hpp ]] ;;
  esac
}
for file in safety/hpc.hpp safety/hpc.cpp firmware/main_hexhpc.cpp firmware/mount_keys.hpp firmware/mount_config.cpp; do
  [ -f "$file" ] || continue
  while IFS= read -r hit; do
    [ -n "$hit" ] || continue
    line=${hit%%:*}; text=${hit#*:}
    inc=$(sed -E 's/^[[:space:]]*#[[:space:]]*include[[:space:]]*"([^"]+)".*/\1/' <<<"$text")
    [ "${inc%%/*}" = "$inc" ] && continue
    if ! hpc_allowed "$file" "$inc"; then
      echo "$file:$line: the HPC may not include \"$inc\" (it shares no ACU code: docs/safety.md, Independence)"
      status=1
    fi
  done < <(grep -nE '^[[:space:]]*#[[:space:]]*include[[:space:]]*"' "$file" 2>/dev/null)
done
exit $status
