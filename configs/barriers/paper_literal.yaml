# The paper's literal barrier numbers (§IV): levels of h = (q1-pi)/4 - (q2-pi)/4 + p1/12 - p2/6
# at -0.5 ... 0.5 with alpha = 5, 3, 1, -1, -3, -5 (the OCR's "5, 3, 1, -1, 3, 5" read as the
# evident sign pattern; docs/paper.md, fact 6).
normal: [0.25, -0.25, 0.0833333333333333, -0.1666666666666667]
levels: [-0.5, -0.3, -0.1, 0.1, 0.3, 0.5]
controls: [5.0, 3.0, 1.0, -1.0, -3.0, -5.0]
initial_patch: nearest
