adjacent: 490
contacts: 291
cut: 58
found: 176
recovered: 176
