# Recording a demonstration: the demo graph with the scripted expert (the demonstrator) planning,
# and demo_recorder writing a rosbag2 (MCAP) bag to `out`; the simulator's first step waits for
# the recorder too.
#   ros2 launch gail_footstep record.launch.yaml suite:=smoke world:=smoke_updown out:=bags/smoke
launch:
  - arg: {name: suite, default: "smoke", description: "suite file or shipped suite name"}
  - arg: {name: world, default: "smoke_updown", description: "world name in the suite"}
  - arg: {name: out, default: "bags/demo", description: "bag directory to create (must not exist)"}
  - arg: {name: params_file, default: "$(find-pkg-share gail_footstep)/config/graph.yaml"}
  - include:
      file: "$(find-pkg-share gail_footstep)/launch/demo.launch.yaml"
      arg:
        - {name: suite, value: "$(var suite)"}
        - {name: world, value: "$(var world)"}
        - {name: expert, value: "true"}
        - {name: start_gate, value: "controller_ready,mapper_ready,recorder_ready"}
        - {name: params_file, value: "$(var params_file)"}
  - node:
      pkg: gail_footstep
      exec: demo_recorder
      param:
        - {name: use_sim_time, value: "true"}
        - {name: out, value: "$(var out)"}
        - {name: suite, value: "$(var suite)"}
        - {name: world, value: "$(var world)"}
