# Sourced by the project's scripts: keeps DDS discovery on this machine.
# Fast DDS would otherwise multicast on every interface. Each run gets its own
# domain id unless the caller chose one.
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
unset ROS_STATIC_PEERS
# The domain: the first id from 1 + pid % 100 on that no other run of this project holds, held
# by a lock on its file while this shell and its children live (uvm_correction/ros/local_dds.py
# takes the same locks).
if [ -z "${ROS_DOMAIN_ID:-}" ]; then
    _uvm_locks="${TMPDIR:-/tmp}/uvm_correction_domains"
    mkdir -p "$_uvm_locks" 2>/dev/null || true
    ROS_DOMAIN_ID=$(( 1 + $$ % 100 ))
    for _uvm_step in $(seq 0 99); do
        _uvm_id=$(( 1 + ($$ + _uvm_step) % 100 ))
        # (no redirection on the exec itself: it would stay on the shell for good)
        if touch "$_uvm_locks/$_uvm_id.lock" 2>/dev/null && exec {_uvm_fd}>>"$_uvm_locks/$_uvm_id.lock"; then
            if flock -n "$_uvm_fd"; then
                ROS_DOMAIN_ID=$_uvm_id
                break
            fi
            exec {_uvm_fd}>&-
        fi
    done
    unset _uvm_locks _uvm_step _uvm_id
fi
export ROS_DOMAIN_ID
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
export ROS_LOG_DIR="${ROS_LOG_DIR:-${TMPDIR:-/tmp}/uvm_correction_ros_log}"
