mission: sub_params
params: { item: forceps }
tree:
  subtree:
    file: helpers/deliver_one.yaml
    params: { itme: $item, to: or_3 }
