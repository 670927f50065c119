resolution: [160, 128]
intrinsics: [.nan, 0, -1, 1e400]
T_BS: {rows: 4, cols: 4, data: [1]}
