"""Layout of the packed state, model and mode codes shared by the kernels.

State vector ``y`` (length 10, every mode):
``[X, Y, theta, s1, s2, X', Y', theta', s1', s2']``; ``s1, s2`` are the
contact parameters of the pivot site while one is closed.
"""

NY = 10
IX, IY, ITH, IS1, IS2 = 0, 1, 2, 3, 4
NQ = 5  # offset of the rates

# modes (MODEL.md section 4)
SEATED = 0
STICK = 1
SLIP = 2
FLIGHT = 3
MODE_NAMES = ("seated", "rocking-stick", "rocking-slip", "free-flight")

# packed model parameters P
P_M, P_I, P_G, P_MU, P_MU0, P_BILATERAL, P_ROCK, P_SIDE0, P_SIDE1, P_ARM = range(10)
NP = 10
