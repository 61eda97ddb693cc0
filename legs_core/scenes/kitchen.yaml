# A 10x10 kitchen with three identical red cups (one is meant) and two other objects.
name: kitchen
size: [10, 10]
cell_size: 0.5
obstacles: [[4, 3], [4, 4], [4, 5], [5, 5], [6, 5], [1, 8], [2, 8]]
objects:
  - {id: cup_window, cell: [8, 8], category: cup, attributes: {color: red}, height: 0.9}
  - {id: cup_table, cell: [2, 5], category: cup, attributes: {color: red}, height: 0.75}
  - {id: cup_floor, cell: [7, 2], category: cup, attributes: {color: red}, height: 0.0}
  - {id: bottle, cell: [6, 7], category: bottle, attributes: {color: green}, height: 0.9}
  - {id: book, cell: [1, 1], category: book, attributes: {color: blue}, height: 0.45}
# what the robot knows besides the walls: furniture (objects stand on its top) and features that
# place words name ("the cup by the window")
landmarks:
  - {name: counter, cells: [[8, 8], [7, 8], [6, 7]], height: 0.9}
  - {name: table, cells: [[2, 5], [3, 5]], height: 0.75}
  - {name: chair, cells: [[1, 1]], height: 0.45}
  - {name: window, cells: [[9, 8]]}
  - {name: door, cells: [[0, 0]]}
robot: {x: 0, y: 0, heading: 0}
target: cup_window
