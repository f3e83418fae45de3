# The policy client (python/egohumanoid/deploy/policy_client.py). Units in key names.
client:
  chunk_every_n_frames: 1    # infer on every Nth camera frame (20 Hz camera -> 20 Hz chunks); the
                             # controller's timeouts.chunk_timeout_ms (90) must exceed N * 50 ms
  expected_width: 224        # camera images of another size are rejected (0 = accept any size)
  expected_height: 224
  state_max_age_ms: 100.0    # observations pair the frame with the newest state no older than this
