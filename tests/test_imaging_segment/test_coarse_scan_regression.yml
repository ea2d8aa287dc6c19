adjacent: 490
contacts: 290
cut: 58
found: 176
recovered: 176
