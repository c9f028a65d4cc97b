"""The defaults the scene builders share, one value for each choice (docs/options.md says when to choose another).

The builders' keyword-only signatures use these names, so ``help(builder)``,
``inspect.signature(builder)`` and ``sphjax scenes`` show the values. A default that belongs
to one builder (its box, its drop size, its Δx) is written in that builder's signature.
"""
CONTACT_LINE = "smooth_image"  # the wall treatment (`model.CONTACT_LINE_TREATMENTS`)
NO_SLIP = True                 # no-slip walls
LATTICE = "square"             # or "hexagonal" (`base.LATTICES`)
KERNEL = "quintic"             # or "wendland_c4" (`kernels.KERNELS`)
DTYPE = "float64"              # or "float32"; float64 needs jax_enable_x64
H_FACTOR = 1.0                 # h/Δx, the paper's choice
DENSITY = 1.0                  # ρ of a phase
VISCOSITY = 0.1                # η of a phase
SIGMA = 1.0                    # σ¹² (fluid–fluid tension)
DT_FACTOR = 1.0                # Δt as a fraction of the stable time step
CHI_FACTOR = 4.0               # background pressure χ in units of the interface-layer dip (`sphjax.scales`)
DELTA = 0.01                   # admissible relative density variation δ of the sound-speed rule
