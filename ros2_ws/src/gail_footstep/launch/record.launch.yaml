# Recording a demonstration: the simulator, the mapper, the swing controller, the scripted expert
# (the demonstrator) and demo_recorder writing a rosbag2 (MCAP) bag to `out`.
#   ros2 launch gail_footstep record.launch.yaml suite:=smoke world:=smoke_updown out:=bags/smoke
launch:
  - arg: {name: suite, default: "smoke", description: "suite file or shipped suite name"}
  - arg: {name: world, default: "smoke_updown", description: "world name in the suite"}
  - arg: {name: out, default: "bags/demo", description: "bag directory to create (must not exist)"}
  - arg: {name: params_file, default: "$(find-pkg-share gail_footstep)/config/graph.yaml"}
  - node:
      pkg: sim_bridge
      exec: sim_node
      param:
        - {from: "$(var params_file)"}
        - {name: suite, value: "$(var suite)"}
        - {name: world, value: "$(var world)"}
        - {name: start_gate_topic, value: "controller_ready,mapper_ready,recorder_ready"}
  - group:
      - set_parameter: {name: use_sim_time, value: "true"}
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
          exec: expert_planner_node
          param:
            - {from: "$(var params_file)"}
            - {name: suite, value: "$(var suite)"}
            - {name: world, value: "$(var world)"}
      - node:
          pkg: gail_footstep
          exec: demo_recorder
          param:
            - {name: out, value: "$(var out)"}
            - {name: suite, value: "$(var suite)"}
            - {name: world, value: "$(var world)"}
