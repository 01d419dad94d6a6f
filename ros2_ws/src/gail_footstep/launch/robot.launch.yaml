# The robot's own nodes: the elevation mapper, the swing controller and the learned footstep
# planner. None reads the world: their terrain is /elevation_map. Nothing here runs the simulator;
# demo.launch.yaml adds it. use_sim_time is set once, here.
launch:
  - arg: {name: use_sim_time, default: "true", description: "follow /clock (the simulator's time)"}
  - arg: {name: policy, default: "gail", description: "a shipped policy name or a .pt path"}
  - arg: {name: safety, default: "none", description: "none (the policy alone) or verifier"}
  - arg: {name: goal_x, default: ".inf", description: "base x in odom past which the policy is done [m]"}
  - arg: {name: params_file, default: "$(find-pkg-share gail_footstep)/config/graph.yaml"}
  - set_parameter: {name: use_sim_time, value: "$(var use_sim_time)"}
  - node:
      pkg: elevation_map
      exec: elevation_mapping_node
      param:
        - {from: "$(var params_file)"}
  - node:
      pkg: gail_footstep
      exec: swing_controller_node
      param:
        - {from: "$(var params_file)"}
  - node:
      pkg: gail_footstep
      exec: footstep_policy_node
      param:
        - {from: "$(var params_file)"}
        - {name: policy, value: "$(var policy)"}
        - {name: safety, value: "$(var safety)"}
        - {name: goal_x_m, value: "$(var goal_x)"}
