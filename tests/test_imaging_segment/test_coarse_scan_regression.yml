adjacent: 490
contacts: 290
cut: 56
found: 176
recovered: 176
