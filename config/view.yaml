# View alignment: human egocentric frames -> the robot's (lower) viewpoint.
# Paper, "View Alignment" + appendix: MoGe depth at 720x1280, a rigid 0.25 m downward camera shift
# with +-0.05 m uniform noise at training time, SD2 inpainting (20 steps, guidance 7.5).
# Loaded by egohumanoid.align.view.config.load_view_config (unknown keys are rejected).

camera:
  fovy_deg: 60.0              # vertical field of view of the source (head) camera [deg]
  width_px: 640               # image size the intrinsics refer to; other sizes are rescaled
  height_px: 360
  height_m: 1.6               # source camera height above the floor [m] (metric scale recovery)
  pitch_down_deg: 30.0        # source camera pitch below the horizon [deg] (headset IMU)

target:
  drop_m: 0.25                # robot camera this far below the human camera [m] (paper)
  train_noise_m: 0.05         # +- uniform noise on drop_m when training=True [m] (paper)
  noise_per_frame: false      # false: one draw per episode (temporally consistent video)
  along_gravity: true         # drop along gravity (uses pitch_down_deg); false: along camera +y
  extra_pitch_down_deg: 0.0   # additional downward pitch of the robot camera [deg]
  T_src_to_dst: []            # calibrated 4x4 row-major (16 numbers); when set, overrides the above

reproject:
  supersample: auto           # integer factor or "auto" (when the output magnifies: upsampling or moving closer)
  prefilter: true             # anti-alias when the output is coarser than the input
  decimate: true              # then subsample the source (2x faster warp, ~0.5 dB PSNR)
  fill_cracks: true           # close one-pixel cracks on continuous surfaces
  near_m: 0.05                # drop points closer than this to the robot camera [m]

depth:
  provider: file              # sim | file | moge
  file_scale: null            # metres per stored unit (null: .npy in m, 16-bit png/tiff in mm)
  moge_weights: ""            # local MoGe model path (or env EGOHUMANOID_MOGE_WEIGHTS)
  moge_device: cpu
  scale_from_floor: false     # rescale depth so the floor is camera.height_m below (scale-free input)

inpaint:
  provider: opencv            # opencv | sd2
  method: telea               # opencv: telea | ns
  radius_px: 3.0              # opencv inpainting radius [px]
  pyramid_levels: 1           # opencv: fill the holes at 1/2^L resolution (0: full; ~6x cheaper at 1, as close to the true view)
  feather_px: 4.0             # paste-back seam feathering inside holes [px]
  sd2_model_path: ""          # local diffusers stable-diffusion-2-inpainting folder (or env EGOHUMANOID_SD2_INPAINT)
  sd2_steps: 20               # paper
  sd2_guidance_scale: 7.5     # paper
  sd2_prompt: ""
  sd2_device: cpu
  seed: 0
  temporal: false             # video: blend hole content with the previous frame's
  temporal_alpha: 0.5         # weight of the current frame in holes seen in both frames

batch_size: 16                # frames per inpainting batch / write batch
