mission: ref_types
params: { item: scissors-mayo }
tree:
  retry:
    times: $item
    do: { pick: {} }
