alpha fit: fitted
complex: 14
linear: 44
nu fit: fitted
sizes:
  2: 20
  3: 10
  4: 11
  5: 1
  6: 2
  7: 4
  9: 2
  10: 2
  11: 1
  14: 1
  17: 1
  22: 1
  35: 1
  64: 1
spanning the box: 22
tau fit: fitted
