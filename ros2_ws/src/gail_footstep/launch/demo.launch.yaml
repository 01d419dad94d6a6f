# The demo graph: the simulator and the robot's nodes, the learned policy planning alone. The
# gail-footstep commands (demo, evaluate --via ros, record) start their graphs from this file.
#   ros2 launch gail_footstep demo.launch.yaml suite:=smoke world:=smoke_updown
launch:
  - arg: {name: suite, default: "smoke", description: "suite file or shipped suite name"}
  - arg: {name: world, default: "smoke_updown", description: "world name in the suite"}
  - arg: {name: policy, default: "gail", description: "a shipped policy name or a .pt path"}
  - arg: {name: safety, default: "none", description: "none (the policy alone) or verifier"}
  - arg: {name: goal_x, default: ".inf", description: "base x in odom past which the policy is done [m]"}
  - arg: {name: expert, default: "false", description: "true: the scripted expert plans instead of the policy"}
  - arg: {name: joint_mode, default: "false", description: "true: a joint-mode policy commands the joints"}
  - arg: {name: start_gate, default: "controller_ready,mapper_ready", description: "sim_node's first step waits for these latched topics (joint mode: policy_ready,mapper_ready)"}
  - arg: {name: params_file, default: "$(find-pkg-share gail_footstep)/config/graph.yaml"}
  - node:
      pkg: sim_bridge
      exec: sim_node
      param:
        - {from: "$(var params_file)"}
        - {name: suite, value: "$(var suite)"}
        - {name: world, value: "$(var world)"}
        - {name: start_gate_topic, value: "$(var start_gate)"}
  - group:
      - include:
          file: "$(find-pkg-share gail_footstep)/launch/robot.launch.yaml"
          arg:
            - {name: policy, value: "$(var policy)"}
            - {name: safety, value: "$(var safety)"}
            - {name: goal_x, value: "$(var goal_x)"}
            - {name: expert, value: "$(var expert)"}
            - {name: joint_mode, value: "$(var joint_mode)"}
            - {name: suite, value: "$(var suite)"}
            - {name: world, value: "$(var world)"}
            - {name: params_file, value: "$(var params_file)"}
