# The policy client (python/egohumanoid/deploy/policy_client.py). Units in key names.
client:
  chunk_every_n_frames: 1    # infer on every Nth camera frame (20 Hz camera -> 20 Hz chunks); the
                             # controller's timeouts.chunk_timeout_ms (90) must exceed N * 50 ms
  expected_width: 224        # camera images of another size are rejected (0 = accept any size)
  expected_height: 224
  state_max_age_ms: 100.0    # observations pair the frame with the newest state no older than this

# openpi:ws://HOST:PORT policies (python/egohumanoid/serve/remote.py): what is sent, how long to wait.
# The paper's pi0.5 reads one head image at 224 x 224 and the prompt (no proprioception); these keys
# must match the server's input transform (docs/openpi/egohumanoid_pi05.py). Any key can be overridden
# per run in the URL: openpi:ws://HOST:PORT?prompt=walk%20to%20the%20bed&reply_timeout_s=0.3
openpi:
  image_key: observation/image   # the head camera image, (224, 224, 3) uint8
  prompt_key: prompt
  prompt: ""                     # the language instruction sent with every observation
  image_width: 224               # resized with padding before sending (0 and 0: send as captured) [px]
  image_height: 224
  send_state: true               # also send time, joints and palm poses under state_prefix (project
                                 # policies served by `egohumanoid serve` need them; openpi ignores them)
  state_prefix: egohumanoid/
  connect_timeout_s: 1.0         # handshake and metadata frame
  reply_timeout_s: 0.5           # a reply later than this is dropped (below controller chunk.max_age_ms);
                                 # pi0.5 takes ~130 ms on an RTX 4090 plus the network
  reconnect_interval_s: 0.5      # at most one connection attempt per interval while the server is away
  max_message_bytes: 67108864    # largest reply accepted [bytes]
