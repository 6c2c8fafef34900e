# A barrier design that works, found with the tool (REPRODUCTION.md, claim C6): the paper's
# method with c/e far above the Table I bound for every pair. normal: auto is the switching
# normal from the linearization (§II remark 2) scaled so that h = X2 - X1 in normal-form units
# (= 6 x the paper's h), so |control| / |level| is each pair's c/e (12.4, 21.9, 43.8, 70.2;
# Table I bound for lambda = 2: 5.83). |alpha| grows outward: 0.439, 1.089, 4.914, 11.238.
normal: auto
levels: [-0.1602, -0.1122, -0.0498, -0.0354, 0.0354, 0.0498, 0.1122, 0.1602]
controls: [11.238, 4.914, 1.089, 0.439, -0.439, -1.089, -4.914, -11.238]
initial_patch: nearest
