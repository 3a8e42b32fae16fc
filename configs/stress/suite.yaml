# The stability suite: each case changes the base scene and says how it must end:
# completes | diverges:<criterion> (exit 3) | rejected (exit 2, one line, nothing written).
name: stability
base: base.yaml
cases:
  # sound speed 10x and 100x the base's 20 m/s; the adaptive step shrinks with it
  stiff_tait_c200:      {set: {physics.eos.speed_of_sound: 200.0, time.end_time: 0.02}, expected: completes}
  stiff_tait_c2000:     {set: {physics.eos.speed_of_sound: 2000.0, time.end_time: 0.004}, expected: completes}
  linear_k_x1000:       {set: {physics.eos: {type: linear, stiffness: 400000.0}, time.end_time: 0.01}, expected: completes}
  # the adaptive step is 0.4 Δx / (c + v) ≈ 1.1e-4 s: twice that is still below Courant number 1
  fixed_dt_2x_cfl:      {set: {time.dt: 2.2e-4}, expected: completes}
  # ten times: Courant number 3.9; the monitor stops it at the first check and names the step to use
  fixed_dt_10x_cfl:     {set: {time.dt: 1.1e-3}, expected: "diverges:cfl"}
  viscosity_x1000:      {set: {physics.viscosity: 1.0}, expected: completes}
  surface_tension_x100: {set: {physics.surface_tension: {coefficient: 20.0, surface_only: true}}, expected: completes}
  # thrown at the far wall at 20 m/s: with c = 20 m/s (Mach 1) the fluid is squeezed past 1.5 ρ0 and
  # the monitor stops it; with c = 200 m/s (Mach 0.1, as WCSPH needs) it stays stable
  impact_20_m_s_c20:    {set: {fluid_blocks.0.velocity: [20.0, 0.0, 0.0], time.end_time: 0.03}, expected: "diverges:density"}
  impact_20_m_s_c200:   {set: {fluid_blocks.0.velocity: [20.0, 0.0, 0.0], physics.eos.speed_of_sound: 200.0, time.end_time: 0.02}, expected: completes}
  # two identical blocks: every particle has a twin at distance 0; the forces stay finite, but the
  # density doubles at once, which the monitor reports (criterion density) with its remedy
  coincident_particles: {set: {fluid_blocks: [{min: [0, 0, 0], max: [0.05715, 0.1143, 0.017145]}, {min: [0, 0, 0], max: [0.05715, 0.1143, 0.017145]}]}, expected: "diverges:density"}
  outside_container:    {set: {fluid_blocks.0.min: [0.5, 0.0, 0.0], fluid_blocks.0.max: [0.55, 0.05, 0.017]}, expected: rejected}
  single_particle:      {set: {fluid_blocks: [{min: [0.1, 0.05, 0.0], max: [0.105715, 0.055715, 0.005715]}]}, expected: completes}
  empty_fluid_block:    {set: {fluid_blocks: [{min: [0.1, 0.05, 0.0], max: [0.1, 0.05, 0.0]}]}, expected: rejected}
  container_below_h:    {set: {container.max: [0.4, 0.17145, 0.005]}, expected: rejected}
  # DFSPH on the same base: no sound speed, so the impact that needs c = 200 m/s in WCSPH is held by
  # the solve; coincident particles are still a density the monitor reports
  dfsph_base:           {set: {physics.solver: dfsph}, expected: completes}
  dfsph_impact_20_m_s:  {set: {physics.solver: dfsph, fluid_blocks.0.velocity: [20.0, 0.0, 0.0], time.end_time: 0.03}, expected: completes}
  dfsph_coincident:     {set: {physics.solver: dfsph, fluid_blocks: [{min: [0, 0, 0], max: [0.05715, 0.1143, 0.017145]}, {min: [0, 0, 0], max: [0.05715, 0.1143, 0.017145]}]}, expected: "diverges:density"}
  dfsph_fixed_dt_10x:   {set: {physics.solver: dfsph, time.dt: 0.02}, expected: "diverges:cfl"}
