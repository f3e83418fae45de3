# LCM channels: name, message type, rate, direction. A run may append a suffix to every name
# (tests give each run its own suffix and port). Documented in README.md.
lcm_url: "udpm://239.255.76.67:7667?ttl=0"
channels:
  action_chunk:       {name: EGO_ACTION_CHUNK,      type: action_chunk_t,       rate: "policy rate (~2-10 Hz)", from: policy,     to: controller}
  robot_state:        {name: EGO_ROBOT_STATE,       type: robot_state_t,        rate: "500 Hz",                from: robot/sim,  to: "controller, policy"}
  joint_command:      {name: EGO_JOINT_CMD,         type: joint_command_t,      rate: "500 Hz",                from: controller, to: robot/sim}
  locomotion_command: {name: EGO_LOCO_CMD,          type: locomotion_command_t, rate: "500 Hz",                from: controller, to: robot/sim}
  camera_rgb:         {name: EGO_CAMERA_RGB,        type: camera_image_t,       rate: "20 Hz",                 from: robot/sim,  to: policy}
  camera_depth:       {name: EGO_CAMERA_DEPTH,      type: camera_image_t,       rate: "20 Hz (on request)",    from: robot/sim,  to: policy}
  controller_status:  {name: EGO_CONTROLLER_STATUS, type: controller_status_t,  rate: "50 Hz",                 from: controller, to: "operator, launcher"}
  operator_command:   {name: EGO_OPERATOR_CMD,      type: operator_command_t,   rate: "on event",              from: operator,   to: controller}
  sim_clock:          {name: EGO_SIM_CLOCK,         type: sim_clock_t,          rate: "every physics step in lock-step", from: sim, to: "controller, policy"}
  dds_bridge_status:  {name: EGO_DDS_BRIDGE_STATUS, type: dds_bridge_status_t,  rate: "50 Hz, and on a trip",  from: dds_bridge, to: "operator, launcher"}
