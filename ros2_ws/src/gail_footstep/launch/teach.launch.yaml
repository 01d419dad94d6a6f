# Teaching by a person: the simulator, the mapper and the swing controller, with teach_node in
# place of the planner. teach_node serves a web page (its URL is in its log) where the person picks
# each leg's next foothold; the safety verifier checks every pick before it is sent.
# `gail-footstep teach` starts this graph with a recorder, one bag per episode.
#   ros2 launch gail_footstep teach.launch.yaml suite:=smoke world:=smoke_updown
launch:
  - arg: {name: suite, default: "smoke", description: "suite file or shipped suite name (only sim_node reads it)"}
  - arg: {name: world, default: "smoke_updown", description: "world name in the suite"}
  - arg: {name: host, default: "127.0.0.1", description: "address the page binds (off loopback: token:= is required)"}
  - arg: {name: port, default: "8780", description: "the page's TCP port"}
  - arg: {name: token, default: "", description: "shared secret of the page's requests"}
  - arg: {name: start_gate, default: "controller_ready,mapper_ready", description: "sim_node's first step waits for these latched topics"}
  - arg: {name: params_file, default: "$(find-pkg-share gail_footstep)/config/graph.yaml"}
  - set_parameter: {name: use_sim_time, value: "true"}
  - node:
      pkg: sim_bridge
      exec: sim_node
      param:
        - {from: "$(var params_file)"}
        - {name: suite, value: "$(var suite)"}
        - {name: world, value: "$(var world)"}
        - {name: start_gate_topic, value: "$(var start_gate)"}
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
      exec: teach_node
      param:
        - {from: "$(var params_file)"}
        - {name: host, value: "$(var host)"}
        - {name: port, value: "$(var port)"}
        - {name: token, value: "$(var token)"}
