# Generated trays with known rings (vision::rings) and what `detect_circles` must achieve on
# each: recall and precision over the listed seeds, centre error ≤ 1.5 px (the match rule), with
# the radius range bounded as given. Rings with less than 60 % of their edge in view are not
# required (a detection of one still counts as correct). Beyond these — sensor noise σ 9 with
# blur σ 1.6 — recall falls to ~94 % (BENCHMARKS.md).
- name: clean rings on cloth
  width: 800
  height: 600
  seeds: [1, 2]
  rings: 12
  min_r: 8
  max_r: 40
  clutter: 0
  occluded: 0.0
  noise: 2
  blur: 0.5
  min_recall: 1.0
  min_precision: 1.0
- name: rings among shafts and jaws
  width: 1024
  height: 768
  seeds: [3, 4, 5]
  rings: 14
  min_r: 8
  max_r: 30
  clutter: 60
  occluded: 0.0
  noise: 4
  blur: 1.0
  min_recall: 0.95
  min_precision: 0.95
- name: noisy and blurred
  width: 1024
  height: 768
  seeds: [6, 7, 8]
  rings: 12
  min_r: 10
  max_r: 30
  clutter: 40
  occluded: 0.0
  noise: 7
  blur: 1.3
  min_recall: 0.95
  min_precision: 0.95
- name: partly covered by what lies on them
  width: 1024
  height: 768
  seeds: [9, 10, 11]
  rings: 14
  min_r: 8
  max_r: 30
  clutter: 40
  occluded: 0.7
  noise: 5
  blur: 1.0
  min_recall: 0.95
  min_precision: 0.95
- name: large picture, large rings
  width: 2048
  height: 1536
  seeds: [12]
  rings: 16
  min_r: 14
  max_r: 60
  clutter: 60
  occluded: 0.3
  noise: 6
  blur: 1.0
  min_recall: 0.95
  min_precision: 0.95
- name: tilted rings, as ellipses
  width: 1024
  height: 768
  seeds: [13, 14, 15, 16, 17, 18]
  rings: 10
  min_r: 10
  max_r: 30
  clutter: 20
  occluded: 0.0
  noise: 4
  blur: 1.0
  tilted: 1.0
  ellipses: true
  # Ellipses are harder (an ellipse's normals do not meet at its centre): measured 87 % / 98 %
  # over six seeds (BENCHMARKS.md).
  min_recall: 0.85
  min_precision: 0.9
