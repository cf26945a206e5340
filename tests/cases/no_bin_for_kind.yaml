mission: no_bin_for_kind
params:
  item: { type: item, default: needle-holder-mayo-hegar }
tree:
  sequence:
    - identify: { item: $item }
    - pick: {}
    - navigate: { to: or_3 }
    - deliver: { at: or_3 }
    - deliver: { at: or_2, bin: trays }
