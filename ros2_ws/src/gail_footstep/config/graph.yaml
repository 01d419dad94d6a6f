# Parameters of the graph's nodes for the launch files (units and meaning: docs/PARAMETERS.md).
# use_sim_time is set once, in launch/robot.launch.yaml (sim_node is the clock and never takes it).
/**/sim_node:
  ros__parameters:
    real_time_factor: 1.0          # [-] paced at real time, to watch it live
    lockstep: true                 # each state tick waits for the controller's command
/**/elevation_mapping_node:
  ros__parameters:
    publish_rate_hz: 5.0           # [Hz] maps per second of scan time
/**/footstep_policy_node:
  ros__parameters:
    safety: "none"                 # the learned policy alone (the verifier: "verifier")
