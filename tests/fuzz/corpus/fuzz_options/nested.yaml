# Nested sections and lists, as the scenario files and launch files have them.
world: {seed: 1, length_m: 1.5e3, structure: {density: 0.25, kinds: [pole, facade]}}
sortie: &a {date: 2017-11-20, time: "11:48"}
again: *a
flags: [true, false, ~, 0x10, -.inf, .nan]
