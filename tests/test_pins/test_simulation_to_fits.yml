alpha fit: fitted
complex: 17
linear: 32
nu fit: fitted
sizes:
  2: 8
  3: 10
  4: 8
  5: 4
  6: 1
  7: 2
  8: 4
  9: 1
  10: 3
  11: 1
  13: 1
  16: 1
  17: 1
  22: 1
  24: 1
  27: 1
  40: 1
spanning the box: 30
tau fit: fitted
