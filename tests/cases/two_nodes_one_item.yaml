mission: two
tree:
  sequence:
    - identify: { item: forceps }
      pick: { attempts: 2 }
