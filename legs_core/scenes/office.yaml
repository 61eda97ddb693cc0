# A 20x20 office floor with desks as obstacles, two look-alike mugs and a sign on the wall.
name: office
size: [20, 20]
cell_size: 1.0
obstacles: [[5, 5], [6, 5], [7, 5], [5, 6], [12, 4], [12, 5], [12, 6], [12, 7], [3, 14], [4, 14], [5, 14], [15, 15], [16, 15], [15, 16], [9, 10], [10, 10], [11, 10]]
objects:
  - {id: mug_desk, cell: [6, 6], category: mug, attributes: {color: white}, height: 0.75}
  - {id: mug_kitchen, cell: [17, 3], category: mug, attributes: {color: white}, height: 0.9}
  - {id: sign, cell: [0, 10], category: sign, attributes: {color: yellow}, height: 1.6}
  - {id: plant, cell: [14, 17], category: plant, attributes: {color: green}, height: 0.0}
  - {id: laptop, cell: [10, 11], category: laptop, attributes: {color: black}, height: 0.75}
# what the robot knows besides the walls: furniture (objects stand on its top) and features that
# place words name ("the mug by the window")
landmarks:
  - {name: desk, cells: [[6, 6], [7, 6]], height: 0.75}
  - {name: counter, cells: [[17, 3], [18, 3]], height: 0.9}
  - {name: shelf, cells: [[0, 10]], height: 1.6}
  - {name: table, cells: [[10, 11], [11, 11]], height: 0.75}
  - {name: window, cells: [[19, 3]]}
  - {name: door, cells: [[0, 0]]}
robot: {x: 1, y: 1, heading: 0}
target: mug_kitchen
