# @package env.disturbance
# A training distribution (ours): every disturbance of section VI / VII-C, each present in a quarter
# of the (vehicle, episode) pairs and at a magnitude uniform in [0.25, 1] x the evaluation's (50 mm
# state noise, 0.5 control noise, 1 N / 0.1 N m pushes). See buv.transforms.disturbance.
state: {enabled: true, std_mm: 50.0, episode_prob: 0.25, gain_min: 0.25}
control: {enabled: true, std: 0.5, episode_prob: 0.25, gain_min: 0.25}
push: {enabled: true, episode_prob: 0.25, gain_min: 0.25}
