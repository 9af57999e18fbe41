# Output of the chance-constrained MPC, published on /ccmpc/output at 500 Hz.
# Leg order FR, FL, RR, RL; joint arrays in Unitree motor order (3 * leg + joint).

uint8 STATUS_SOLVED = 0             # OSQP solved to tolerance
uint8 STATUS_SOLVED_INACCURATE = 1  # OSQP stopped at the iteration/time cap, solution used
uint8 STATUS_FALLBACK_PREVIOUS = 2  # solve failed; previous solution (shifted) used
uint8 STATUS_FALLBACK_STATIC = 3    # solve failed; static force distribution used
uint8 STATUS_NOT_READY = 4          # inputs missing; outputs are not to be used

std_msgs/Header header         # stamp: time of the state the MPC solved for; frame_id "odom"
uint64 tick                    # tick of the LowState / estimate this output was computed from
float64[12] grf                # ground reaction force on each foot (ground -> foot), world frame, N; (fx, fy, fz) per leg
float64[12] tau_ff             # feed-forward joint torques -J^T f, N m
float64[12] q_ref              # reference joint positions, rad
float64[12] dq_ref             # reference joint velocities, rad/s
float64[4] contact             # reference contact state per leg: 1 stance, 0 swing
float64[4] phase_time_left     # time left in each leg's current stance or swing phase, s
float64[12] foot_position_ref  # reference foot positions, world frame, m
geometry_msgs/Pose base_pose_ref    # reference base pose (odom frame) at the first horizon step
geometry_msgs/Twist base_twist_ref  # reference base twist: linear in world frame, angular in world frame
float64[3] command             # the command this output tracks, body frame: vx, vy (m/s), wz (rad/s),
                               # after the ramp and the heading hold (go2_common.heading); the policy observes it
float64 solve_time_ms          # end-to-end computation time of this output, ms
uint32 iterations              # OSQP iterations
uint8 status                   # STATUS_*
bool command_clamped           # the commanded velocity was outside the dataset grid and was clamped
