# A rose of `petals` lobes, kept off the origin by `inner`; equally spaced by arc length.
defaults:
  - /schema/curve/rose@_here_
  - _self_

n_waypoints: 140          # N
petals: 5
radius: 90.0              # lobe tips, px
inner: 0.5                # valleys at inner * radius
