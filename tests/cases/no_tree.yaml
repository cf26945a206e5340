mission: lonely
params: { item: forceps }
