# @package _global_
# Perception optics cell: the default optics (PSF 1.2 px, read noise 1 DN, full well 10000 e-, cell contrast 0.12 + rim 0.25) (every other optic at its default; camera at 60 fps, no latency).
defaults:
  - /schema/perception/default@perception
  - override /sensing: camera
  - _self_

perception:
  name: optics_default
  about: "the default optics (PSF 1.2 px, read noise 1 DN, full well 10000 e-, cell contrast 0.12 + rim 0.25)"
sensing:
  microscope:
    psf_sigma: 1.2
