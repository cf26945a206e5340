mission: tabs
tree:
  sequence:
	- dock: {}
