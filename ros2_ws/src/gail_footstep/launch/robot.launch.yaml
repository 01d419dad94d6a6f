# The robot's own nodes: the elevation mapper, the swing controller and the footstep planner. The
# planner is the learned policy, or with expert:=true the scripted expert (the demonstrator, the
# one node besides the simulator that reads the world: suite and world). The mapper and the
# controller read no world: their terrain is /elevation_map. Nothing here runs the simulator;
# demo.launch.yaml adds it. use_sim_time is set once, here.
launch:
  - arg: {name: use_sim_time, default: "true", description: "follow /clock (the simulator's time)"}
  - arg: {name: policy, default: "gail", description: "a shipped policy name or a .pt path"}
  - arg: {name: safety, default: "none", description: "none (the policy alone) or verifier"}
  - arg: {name: goal_x, default: ".inf", description: "base x in odom past which the policy is done [m]"}
  - arg: {name: expert, default: "false", description: "true: the scripted expert plans instead of the policy"}
  - arg: {name: joint_mode, default: "false", description: "true: a joint-mode policy commands the joints (no swing controller)"}
  - arg: {name: suite, default: "smoke", description: "the expert's world (only the expert reads it)"}
  - arg: {name: world, default: "smoke_updown", description: "world name in the suite"}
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
      unless: "$(var joint_mode)"
      param:
        - {from: "$(var params_file)"}
  - node:
      pkg: gail_footstep
      exec: footstep_policy_node
      unless: "$(var expert)"
      param:
        - {from: "$(var params_file)"}
        - {name: policy, value: "$(var policy)"}
        - {name: safety, value: "$(var safety)"}
        - {name: goal_x_m, value: "$(var goal_x)"}
  - node:
      pkg: gail_footstep
      exec: expert_planner_node
      if: "$(var expert)"
      param:
        - {from: "$(var params_file)"}
        - {name: suite, value: "$(var suite)"}
        - {name: world, value: "$(var world)"}
