# The candy ocean as the paper ran it (Wang 2023: Müller et al. 2003 SPH): weakly compressible,
# summed density and the Tait pressure with c = 25 m/s; the default scene now runs DFSPH.
extends: candy_ocean.yaml
name: candy_ocean_mueller2003
physics: {solver: wcsph}
