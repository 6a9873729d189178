"""The model: the paper's mathematics in SymPy, the one source of truth.

Platforms as data (q, T, A(q), B(q)), the derived dynamics (7)–(9), kinematics (6), the error
model (19)–(24), (58)–(59), the kinematic laws (21)–(23), (70)–(71), the NN pieces (10)–(16),
(27), (43)–(44), the Lyapunov function and its derivatives (45)–(67), the chained form
(68)–(71), named intermediates (staging) and the one SymPy → CasADi lowering.
Nothing here imports another stage.
"""
