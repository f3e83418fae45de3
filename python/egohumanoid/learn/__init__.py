"""The local vision-language-action policy and its co-training (issue 11).

Modules, bottom-up: ``text`` (hashed bag-of-words instruction features), ``norm`` (openpi
quantile normalisation), ``model`` (the VLA: vision encoder, FiLM fusion, flow-matching head for
the continuous dims, categorical / Bernoulli heads for the discrete ones), ``data`` (LeRobot
v2.1 reader, memory-mapped frame cache, 50-step action windows), ``idle`` (which frames are
samples: a demonstration's waits are not), ``sampler`` (exact robot:human ratio per batch),
``configs`` (training configs registry), ``checkpoint`` (safetensors), ``train`` (the loop, DDP),
``train_cli`` (``egohumanoid train``) and ``openloop`` (a checkpoint against its training episodes).
"""
