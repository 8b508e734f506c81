# Sourced by <prefix>/lib/gaitstab_nodes/<node> (what `ros2 run gaitstab_nodes <node>` and launch_ros start):
# the node runs on the ROS 2 Jazzy wheels of the Python environment it is installed in (<prefix>, e.g. .venv),
# also where a system ROS 2 is sourced (another Python, its own rclpy and libraries); the two meet on DDS only.
#   GAITSTAB_PREFIX    <prefix>, from the wrapper's own path ($0 = <prefix>/lib/gaitstab_nodes/<node>)
#   PYTHONPATH, LD_LIBRARY_PATH   without the entries under the other prefixes on AMENT_PREFIX_PATH (a sourced
#                      /opt/ros/jazzy/lib/python3.12/site-packages would shadow the environment's rclpy)
#   AMENT_PREFIX_PATH  <prefix> alone: the RMW and type support are looked up there
#   RMW_IMPLEMENTATION dropped, with a warning, if <prefix> has no such RMW (rmw_fastrtps_cpp is used)
# docs/ros2.md explains the set-up.

GAITSTAB_PREFIX=$(CDPATH='' cd -- "$(dirname -- "$0")/../.." && pwd -P) || exit 1

_gaitstab_ifs=$IFS
set -f  # no globbing of path entries
IFS=:
_gaitstab_others=  # the other ament prefixes, as written and resolved
for _gaitstab_p in ${AMENT_PREFIX_PATH:-}; do
    [ -n "$_gaitstab_p" ] || continue
    _gaitstab_r=$(CDPATH='' cd -- "$_gaitstab_p" 2>/dev/null && pwd -P) || _gaitstab_r=$_gaitstab_p
    [ "$_gaitstab_r" = "$GAITSTAB_PREFIX" ] || _gaitstab_others="$_gaitstab_others:$_gaitstab_p:$_gaitstab_r"
done

# $1 (a ':' list) without the entries under another prefix; entries under <prefix> itself are always kept
_gaitstab_filter() {
    _gaitstab_out=
    for _gaitstab_e in $1; do
        [ -n "$_gaitstab_e" ] || continue
        _gaitstab_keep=1
        case "$_gaitstab_e/" in
            "$GAITSTAB_PREFIX"/*) ;;
            *) for _gaitstab_o in $_gaitstab_others; do
                   [ -n "$_gaitstab_o" ] || continue
                   case "$_gaitstab_e/" in "$_gaitstab_o"/*) _gaitstab_keep= ;; esac
               done ;;
        esac
        [ -z "$_gaitstab_keep" ] || _gaitstab_out=${_gaitstab_out:+$_gaitstab_out:}$_gaitstab_e
    done
    printf '%s' "$_gaitstab_out"
}

PYTHONPATH=$(_gaitstab_filter "${PYTHONPATH:-}")
LD_LIBRARY_PATH=$(_gaitstab_filter "${LD_LIBRARY_PATH:-}")
IFS=$_gaitstab_ifs
set +f
if [ -n "$PYTHONPATH" ]; then export PYTHONPATH; else unset PYTHONPATH; fi
if [ -n "$LD_LIBRARY_PATH" ]; then export LD_LIBRARY_PATH; else unset LD_LIBRARY_PATH; fi
AMENT_PREFIX_PATH=$GAITSTAB_PREFIX
export AMENT_PREFIX_PATH
unset _ROS_WHEELS_BOOTSTRAP_COMPLETE  # the wheels' bootstrap sets LD_LIBRARY_PATH for <prefix> again
if [ -n "${RMW_IMPLEMENTATION:-}" ] && [ ! -e "$GAITSTAB_PREFIX/lib/lib$RMW_IMPLEMENTATION.so" ]; then
    echo "[gaitstab_nodes] RMW_IMPLEMENTATION=$RMW_IMPLEMENTATION is not installed in $GAITSTAB_PREFIX:" \
         "using rmw_fastrtps_cpp (DDS interoperates with the other nodes)" >&2
    unset RMW_IMPLEMENTATION
fi
unset _gaitstab_ifs _gaitstab_others _gaitstab_p _gaitstab_r _gaitstab_e _gaitstab_o _gaitstab_keep _gaitstab_out
