# The candy ocean coloured by position instead of velocity (Wang 2023, Figs. 4-5): hue is the
# direction of (x, y) from the bottle's centre, saturation its distance over 6 cm, squared.
extends: candy_ocean.yaml
name: candy_ocean_position
color: {space: position, scale: 0.06, exponent: 2.0}
output:
  render: {color: position}
