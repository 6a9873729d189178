"""Verification: inequality claims checked by sampling (statistical), IPOPT falsification and
Arb branch-and-bound certificates (sound); Lyapunov and trajectory claims, mutants, campaigns."""
