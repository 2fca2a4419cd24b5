# @package _global_
# Perception optics cell: PSF sigma 2 px (defocus) (every other optic at its default; camera at 60 fps, no latency).
defaults:
  - /schema/perception/default@perception
  - override /sensing: camera
  - _self_

perception:
  name: optics_psf_2
  about: "PSF sigma 2 px (defocus)"
sensing:
  microscope:
    psf_sigma: 2.0
