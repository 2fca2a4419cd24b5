# @package _global_
# Perception optics cell: PSF sigma 3 px (strong defocus) (every other optic at its default; camera at 60 fps, no latency).
defaults:
  - /schema/perception/default@perception
  - override /sensing: camera
  - _self_

perception:
  name: optics_psf_3
  about: "PSF sigma 3 px (strong defocus)"
sensing:
  microscope:
    psf_sigma: 3.0
