alpha fit: fitted
complex: 0
linear: 17
nu fit: fitted
sizes:
  2: 12
  3: 3
  4: 2
spanning the box: 0
tau fit: no sizes in the fit range n=7 (sizes span 2..4)
