mission: wrong_type
tree:
  sequence:
    - identify: { item: scissors-mayo }
    - pick: { attempts: two }
