# Labels for the three real frames of ../shared/data/pointing (README there: MIT-licensed frames of
# a person pointing at one of four blue cups on the floor, RealSense D435, 1280x720).
# Written by hand for issue 18 by looking at each frame: item boxes are (x0, y0, x1, y1) pixels of
# the full frame; every instruction lists the items it refers to (several: it is ambiguous).
# The cups do not move between the frames, so the instructions are shared; the people do move.
# Split: 0126_t1 is used to fit the calibration, 0126_t2 and 0126_t3 are held out.
image_root: ../../../../../shared/data/pointing
instructions:
  # cup A, the leftmost
  - {text: "the blue cup on the left", referents: [cup_a]}
  - {text: "the left one", referents: [cup_a]}
  - {text: "the leftmost cup", referents: [cup_a]}
  - {text: "the cup on the far left", referents: [cup_a]}
  - {text: "the first cup from the left", referents: [cup_a]}
  - {text: "the fourth cup from the right", referents: [cup_a]}
  - {text: "the cup nearest the window", referents: [cup_a]}
  - {text: "the cup by the window", referents: [cup_a]}
  - {text: "the blue cup furthest to the left", referents: [cup_a]}
  # cup B
  - {text: "the second cup from the left", referents: [cup_b]}
  - {text: "the second from the left", referents: [cup_b]}
  - {text: "the third cup from the right", referents: [cup_b]}
  - {text: "the second blue cup from the left", referents: [cup_b]}
  # cup C
  - {text: "the second cup from the right", referents: [cup_c]}
  - {text: "the third cup from the left", referents: [cup_c]}
  - {text: "the third from the left", referents: [cup_c]}
  - {text: "the second blue cup from the right", referents: [cup_c]}
  # cup D, the rightmost
  - {text: "the blue cup on the right", referents: [cup_d]}
  - {text: "the right one", referents: [cup_d]}
  - {text: "the rightmost cup", referents: [cup_d]}
  - {text: "the cup on the far right", referents: [cup_d]}
  - {text: "the first cup from the right", referents: [cup_d]}
  - {text: "the fourth cup from the left", referents: [cup_d]}
  - {text: "the cup nearest the door", referents: [cup_d]}
  - {text: "the cup by the door", referents: [cup_d]}
  - {text: "the cup closest to the door", referents: [cup_d]}
  # ambiguous: the words fit several cups equally
  - {text: "the blue cup", referents: [cup_a, cup_b, cup_c, cup_d]}
  - {text: "a cup", referents: [cup_a, cup_b, cup_c, cup_d]}
  - {text: "the blue one", referents: [cup_a, cup_b, cup_c, cup_d]}
  - {text: "find the cup", referents: [cup_a, cup_b, cup_c, cup_d]}
  - {text: "the middle cup", referents: [cup_b, cup_c]}
  - {text: "the cup in the middle", referents: [cup_b, cup_c]}
frames:
  - image: 0126_t1_color.png
    split: fit
    items:
      cup_a: {box: [409, 501, 443, 543], kind: object, noun: cup, colours: [blue]}
      cup_b: {box: [581, 469, 607, 507], kind: object, noun: cup, colours: [blue]}
      cup_c: {box: [749, 461, 775, 499], kind: object, noun: cup, colours: [blue]}
      cup_d: {box: [917, 497, 951, 539], kind: object, noun: cup, colours: [blue]}
      door: {box: [1083, 0, 1280, 500], kind: door, noun: door, colours: [brown]}
      window: {box: [0, 25, 85, 265], kind: window, noun: window}
      cabinet: {box: [929, 69, 1115, 403], kind: furniture, noun: cabinet, colours: [white]}
      person: {box: [573, 88, 747, 426], kind: person, noun: woman, colours: [black]}
      seated_person: {box: [725, 573, 880, 720], kind: person, noun: person, colours: [brown]}
  - image: 0126_t2_color.png
    split: held_out
    items:
      cup_a: {box: [409, 501, 443, 543], kind: object, noun: cup, colours: [blue]}
      cup_b: {box: [581, 469, 607, 507], kind: object, noun: cup, colours: [blue]}
      cup_c: {box: [749, 461, 775, 499], kind: object, noun: cup, colours: [blue]}
      cup_d: {box: [917, 497, 951, 539], kind: object, noun: cup, colours: [blue]}
      door: {box: [1083, 0, 1280, 500], kind: door, noun: door, colours: [brown]}
      window: {box: [0, 25, 85, 265], kind: window, noun: window}
      cabinet: {box: [929, 69, 1115, 403], kind: furniture, noun: cabinet, colours: [white]}
      person: {box: [615, 88, 763, 426], kind: person, noun: woman, colours: [black]}
      seated_person: {box: [693, 583, 827, 720], kind: person, noun: person, colours: [brown]}
  - image: 0126_t3_color.png
    split: held_out
    items:
      cup_a: {box: [401, 501, 443, 547], kind: object, noun: cup, colours: [blue]}
      cup_b: {box: [581, 469, 607, 507], kind: object, noun: cup, colours: [blue]}
      cup_c: {box: [749, 461, 775, 499], kind: object, noun: cup, colours: [blue]}
      cup_d: {box: [917, 497, 951, 539], kind: object, noun: cup, colours: [blue]}
      door: {box: [1083, 0, 1280, 500], kind: door, noun: door, colours: [brown]}
      window: {box: [0, 25, 85, 265], kind: window, noun: window}
      cabinet: {box: [929, 69, 1115, 403], kind: furniture, noun: cabinet, colours: [white]}
      person: {box: [555, 88, 727, 426], kind: person, noun: woman, colours: [black]}
      seated_person: {box: [700, 565, 840, 720], kind: person, noun: person, colours: [brown]}
