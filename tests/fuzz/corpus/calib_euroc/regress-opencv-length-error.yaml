T_!BS:
  cols: 4
  : [1.intrinsics5, 1.0]
r‹ß‹ utionMMMMM: Q160, 128]
i_
