# The demo graph: the simulator and the robot's nodes, the learned policy planning alone.
#   ros2 launch gail_footstep demo.launch.yaml suite:=smoke world:=smoke_updown
launch:
  - arg: {name: suite, default: "smoke", description: "suite file or shipped suite name"}
  - arg: {name: world, default: "smoke_updown", description: "world name in the suite"}
  - arg: {name: policy, default: "gail", description: "a shipped policy name or a .pt path"}
  - arg: {name: safety, default: "none", description: "none (the policy alone) or verifier"}
  - arg: {name: goal_x, default: ".inf", description: "base x in odom past which the policy is done [m]"}
  - arg: {name: params_file, default: "$(find-pkg-share gail_footstep)/config/graph.yaml"}
  - node:
      pkg: sim_bridge
      exec: sim_node
      param:
        - {from: "$(var params_file)"}
        - {name: suite, value: "$(var suite)"}
        - {name: world, value: "$(var world)"}
  - group:
      - include:
          file: "$(find-pkg-share gail_footstep)/launch/robot.launch.yaml"
          arg:
            - {name: policy, value: "$(var policy)"}
            - {name: safety, value: "$(var safety)"}
            - {name: goal_x, value: "$(var goal_x)"}
            - {name: params_file, value: "$(var params_file)"}
