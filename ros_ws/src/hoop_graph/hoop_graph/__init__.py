"""The hoop graph's shared ROS parts (SPEC §6): `contract` (topics, types, QoS), `msg_conv`
(messages <-> numpy), `input_guard` (bad input dropped and counted), `params` (parameter
specs, graph.yaml), `node` (node base, main loop), `testing` (the test peer)."""
