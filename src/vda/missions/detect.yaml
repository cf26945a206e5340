mission: vda_detect
tree:
  identify: {}
