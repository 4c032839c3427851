# re-gait parameters for the Robo-Erectus humanoid, in the ROS 2 params-file shape.
# Units are in the names; the bound of each value is in the comment. Unknown keys are errors.
re_gait:
  ros__parameters:
    urdf: ""                     # empty: the embedded urdf/robo_erectus.urdf; embedded:robo_erectus or
                                 # embedded:re_sagittal7: a built-in robot; else a file path (must exist)
    use_sim_time: false          # true: tick and stamp on /clock (rosgraph_msgs/Clock), stream nothing without it
    # The robot's roles. Without this section the names of the checked-in URDFs are used (as
    # below for robo_erectus.urdf; a planar leg such as re_sagittal7.urdf's gets ~ in the slots it
    # lacks). Give it for a URDF with other names; keys left out take the values below. Checked
    # against the URDF when the gait is built; errors name the role (robot.left_leg[3]: ...).
    # robot:
    #   left_leg: [left_hip_yaw, left_hip_roll, left_hip_pitch, left_knee, left_ankle_pitch, left_ankle_roll]
    #   right_leg: [right_hip_yaw, right_hip_roll, right_hip_pitch, right_knee, right_ankle_pitch, right_ankle_roll]
    #                              # slots: hip yaw, hip roll, hip pitch, knee, ankle pitch, ankle roll
    #                              # (~ for none); the joints from the root to the sole, in order
    #   left_sole: left_sole       # sole frame links: xy plane on the sole, z up
    #   right_sole: right_sole
    #   mirror:                    # [left, right] joint pairs, the legs slot by slot among them;
    #     - [left_hip_yaw, right_hip_yaw]          # a joint in no pair is its own image
    #     - [left_hip_roll, right_hip_roll]
    #     - [left_hip_pitch, right_hip_pitch]
    #     - [left_knee, right_knee]
    #     - [left_ankle_pitch, right_ankle_pitch]
    #     - [left_ankle_roll, right_ankle_roll]
    #     - [left_shoulder_pitch, right_shoulder_pitch]
    #     - [left_shoulder_roll, right_shoulder_roll]
    #     - [left_elbow_yaw, right_elbow_yaw]
    #     - [left_elbow_pitch, right_elbow_pitch]
    #   left_arm_swing: left_shoulder_pitch    # joint of gait.arm_swing_rad (~: none)
    #   right_arm_swing: right_shoulder_pitch
    #   sole_rectangle: ~          # ~: each foot's collision box; needed when a foot's collision is a mesh:
    #                              # {length_m: 0.13, width_m: 0.08, center_m: [0.01, 0.0]}
    #                              # (0, 1] m, (0, 1] m, centre [-1, 1] m in the left sole frame (y mirrored on the right)
    stand:
      pelvis_drop_m: 0.03        # [0, 0.15] pelvis lowered from straight legs (bent knees)
    gait:
      step_length_m: 0.04        # [0, 0.12] forward displacement of one step
      step_height_m: 0.03        # [0.005, 0.08] swing-sole clearance at the apex
      step_period_s: 0.6         # [0.2, 5] one step, half a gait cycle
      double_support_ratio: 0.2  # [0.05, 0.6] fraction of a step in double support
      apex_ratio: 0.5            # [0.2, 0.8] apex time as a fraction of single support
      blend_ratio: 0.25          # [0.05, 0.45] swing-leg blend into its footprint lock, each end
      arm_swing_rad: 0.0         # [0, 0.6] counter-phase shoulder-pitch swing (0: hold)
      landing_clearance_m: 0.001 # [0, 0.01] swing sole arrives this high, set down early in double support
    cost:
      zmp_weight: 0.5            # [0, 1] beta_f; the torque weight beta_g = 1 - beta_f
      zmp_scale_m: 0.01          # (0, 1] ZMP deviation that costs 1/2
      torque_scale_nm: 1.0       # (0, 100] joint torque that costs 1
      samples_per_step: 100      # [5, 10000] dense sampling (the paper's s_n = 10 per gait is 5)
      min_zmp_margin_m: 0.005    # [0, 0.05] ZMP kept this far inside the support polygon
      balance: full              # full (x and y) | sagittal (x only, the paper's planar model)
      servo_stall_error_rad: 0.0523599  # [0, 0.35] servo angle error at stall torque (3 deg); 0: no servo model
      rotor_inertia_kg_m2: 0.01  # [0, 1] servo rotor inertia reflected to each joint
      max_pelvis_tilt_rad: 0.174533  # [0.01, pi] pelvis (and torso) kept within 10 deg of upright
      max_effort_fraction: 1.0   # [0.3, 1] torque reserve: planned torque within this share of the URDF effort
    optimizer:
      algorithm: eda             # eda (the default: full-covariance Gaussian EDA) | pbilc (the paper's)
      population: 20             # [3, 10000] P; eda: even (mirrored pairs)
      selected: 5                # eda: 2 <= Q < P/2 (mirrored pairs); pbilc: 2 <= Q < P
      learning_rate: 0.1         # (0, 1] PBILc's alpha, unused by the eda (the paper's 0.01 is the `paper` preset)
      iterations: 200            # [1, 100000]; 1 + P x iterations cost evaluations
      seed: 1                    # RNG seed; 0 draws a fresh one and reports it
      search_radius_rad: 0.3     # (0, 1.5] each variable searched this far from its start
      initial_sigma_rad: 0.02    # (0, 1] initial spread of every variable
      threads: 2                 # [1, 64] evaluation threads
      max_evaluations: 100000    # [1, 1e8] a run of more (1 + P x iterations) is refused
    node:
      servo_rate_hz: 100.0       # [1, 1000] setpoint rate on /joint_trajectory and /zmp
      lookahead_points: 4        # [1, 100] trajectory points per message, (k+1)/rate apart
      service_mapping: auto      # auto (from RMW_IMPLEMENTATION) | enhanced | cyclone
      stream_reliability: auto   # auto (reliable up to 273 Hz) | reliable | best_effort
      diagnostics_period_s: 1.0  # [0.1, 60] period of /diagnostics
      servo_priority: 50         # [0, 99] real-time priority of the servo thread when allowed (0: normal scheduler)
      record_dir: ""             # record /joint_trajectory, /zmp and /diagnostics into this new bag directory; empty: do not record
      record_compression: zstd   # zstd | lz4 | none: chunk compression of the recording
      record_chunk_kib: 1024     # [16, 65536] uncompressed size of a recording's chunks
      record_fsync: true         # sync each finished chunk to the device (false: leave it to the kernel)
      optimize_timeout_s: 60.0   # [0.1, 3600] /optimize_gait answers the best so far after this
      gait_cache_dir: ""         # gaits found are kept here; "" = ~/.cache/re-gait/gaits, off = none
      shutdown_timeout_s: 3.0    # [0.1, 30] SIGINT/SIGTERM while walking: controlled stop within this
      imu_topic: imu             # the torso IMU (sensor_msgs/Imu); "": none, no fall detection
      imu_timeout_s: 0.1         # [0.005, 10] no reading this long: the IMU stopped, open loop
      imu_max_rate_rad_s: 20.0   # [1, 1000] orientation turning faster between readings: a jump, open loop
      imu_recover_s: 1.0         # [0, 60] trusted readings this long after a fault: closed loop again
      left_foot_wrench_topic: left_foot/wrench    # the feet's contact wrenches (geometry_msgs/WrenchStamped,
      right_foot_wrench_topic: right_foot/wrench  # sole frames); "": none, no centre-of-pressure feedback
      fall:
        tilt_rad: 0.5            # [0.05, 1.5] torso tilt past which the robot has fallen
        rate_rad_s: 3.0          # [0.1, 50] roll/pitch rate past which it has fallen
        upright_rad: 0.15        # [0.01, tilt_rad) standing again under this: /reset is accepted
        response: crouch         # crouch (stream a crouch, rate-limited) | limp (stop streaming)
        crouch_drop_m: 0.06      # [0, 0.15] the crouch: the pelvis this much below the stand
      stabiliser:                # the torso's attitude (IMU against the plan) fed back at the ankles and hips
        enabled: true            # false: open loop even with a trusted IMU
        pitch:
          ankle_p: 1.0           # [0, 5] rad of ankle pitch per rad of pitch error
          ankle_d: 0.05          # [0, 1] rad per rad/s of pitch rate error
          hip_p: 0.3             # [0, 5] rad of hip pitch per rad of pitch error
          hip_d: 0.0             # [0, 1] rad per rad/s
        roll:
          ankle_p: 1.0           # [0, 5] rad of ankle roll per rad of roll error
          ankle_d: 0.05          # [0, 1] rad per rad/s of roll rate error
          hip_p: 0.3             # [0, 5] rad of hip roll per rad of roll error
          hip_d: 0.0             # [0, 1] rad per rad/s
        max_correction_rad: 0.1  # [0, 0.5] largest correction of one joint
        max_rate_rad_s: 1.0      # [0.01, 5] fastest change of a correction
        deadband_rad: 0.02       # [0, 0.2] attitude errors within this are left uncorrected
        cop:                     # the stance ankle's compliance to the feet's measured centre of pressure
          roll_gain_rad_s_per_m: 0.0   # [0, 200] sole roll rate per m of CoP beside the plan's (0: off; 40 tried)
          pitch_gain_rad_s_per_m: 0.0  # [0, 200] sole pitch rate per m of CoP ahead of the plan's
          deadband_m: 0.01       # [0, 0.05] CoP differences within this are not fed back
          leak_s: 0.5            # [0.01, 10] time constant of the return to no turn
          max_rad: 0.1           # [0, 0.5] largest turn
          min_force_n: 5.0       # [0.1, 1000] a stance foot carrying less is not fed back
      touchdown:                 # early and late footfalls (the foot wrench topics) shift the walk's phase
        enabled: false           # true: read the feet's wrenches and retime the walk at each footfall
        contact_force_n: 10.0    # [0.1, 1000] a foot carrying this is on the floor
        early_window_s: 0.1      # [0, 1] a contact this close before the planned touchdown is an early one
        on_time_s: 0.02          # [0, 0.5] a footfall this close to the planned one is on time; later is late
        max_delay_s: 0.1         # [0, 1] longest wait for a late foot (the walk's clock stopped)
        extend_rate_m_s: 0.05    # [0, 0.5] a late foot is lowered this fast while the walk waits
        max_extension_m: 0.008   # [0, 0.03] largest offset of a sole (lowered late, held up early)
        max_speedup: 1.0         # [0, 3] the clock runs at most 1 + this to catch up an early footfall
