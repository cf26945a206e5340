mission: unknown_item
params:
  item: { type: item, default: forceps-adsn }
tree:
  sequence:
    - identify: { item: scisors-mayo }
    - identify: { item: $item }
