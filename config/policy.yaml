# The policy's image input: the one definition of its size. Every frame a policy is trained on or
# sent is this size (the LeRobot export, the view-aligned human frames, what an openpi: client sends;
# python/egohumanoid/policy_input.py). The head camera renders at its own size (config/robot/g1.yaml).
input:
  image_size_px: 224         # side of the square image [px]; pi0.5 reads 224 x 224

# The policy client (python/egohumanoid/deploy/policy_client.py). Units in key names.
client:
  chunk_every_n_frames: 1    # infer on every Nth camera frame (20 Hz camera -> 20 Hz chunks), unless a
                             # checkpoint's deploy.json says otherwise (deploy/settings.py); the
                             # controller's timeouts.chunk_timeout_ms (90) must exceed N * 50 ms
  check_image_size: true     # reject camera images whose size is not the head camera's (config/robot/g1.yaml)
  state_max_age_ms: 100.0    # observations pair the frame with the newest state no older than this

# openpi:ws://HOST:PORT policies (python/egohumanoid/serve/remote.py): what is sent, how long to wait.
# The paper's pi0.5 reads one head image at 224 x 224 and the prompt (no proprioception); these keys
# must match the server's input transform (docs/openpi/egohumanoid_pi05.py). Any key can be overridden
# per run in the URL: openpi:ws://HOST:PORT?prompt=walk%20to%20the%20bed&reply_timeout_s=0.3
openpi:
  image_key: observation/image   # the head camera image, input.image_size_px square, uint8
  prompt_key: prompt
  prompt: ""                     # the language instruction sent with every observation
  resize_image: true             # resized with padding to input.image_size_px before sending (false: as captured)
  send_state: true               # also send time, joints and palm poses under state_prefix (project
                                 # policies served by `egohumanoid serve` need them; openpi ignores them)
  state_prefix: egohumanoid/
  connect_timeout_s: 1.0         # handshake and metadata frame
  reply_timeout_s: 0.5           # a reply later than this is dropped (below controller chunk.max_age_ms);
                                 # pi0.5 takes ~130 ms on an RTX 4090 plus the network
  reconnect_interval_s: 0.5      # at most one connection attempt per interval while the server is away
  max_message_bytes: 67108864    # largest reply accepted [bytes]
