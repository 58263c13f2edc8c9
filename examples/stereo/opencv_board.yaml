# A real stereo pair: OpenCV's sample chessboard photos (Debian package opencv-doc;
# the images are OpenCV's, not part of this repository). Calibrate the rig from all
# 13 pairs with the square as the unit of length (its true size is not published),
# then model the board in pair 01 as a rectangle through its extreme inner corners:
#   D=/usr/share/doc/opencv-doc/examples/data
#   build/model/model calibrate --left $D/left*.jpg --right $D/right*.jpg --board 9x6 --square 1 -o opencv_rig.yaml
#   build/model/model run examples/stereo/opencv_board.yaml --calibration opencv_rig.yaml --out board_out
# Expected: width 8 and height 5 (squares), a flat rectangle with right angles.
# Each corner is the meeting point of two square boundaries through it; its
# rectangles lie along the middle of the two squares' sides next to the corner
# on each boundary (away from the crossings), 4 px either side of the edge.
format: vgrasp.operator_script/1
scene: opencv_chessboard_pair01
calibration: opencv_rig.yaml
views:
  - {name: pair01, left: /usr/share/doc/opencv-doc/examples/data/left01.jpg, right: /usr/share/doc/opencv-doc/examples/data/right01.jpg}
objects:
  - name: board
    type: rectangle
    view: pair01
    detector: sobel
    threshold: 30
    vertices:
      - name: 1
        left: [[246, 88, 27, 10], [276, 86, 28, 10], [240, 96, 9, 28], [241, 128, 9, 28]]
        right: [[129, 104, 24, 10], [155, 101, 25, 11], [124, 112, 9, 28], [124, 144, 10, 27]]
      - name: 2
        left: [[480, 82, 31, 9], [444, 82, 31, 9], [509, 89, 10, 31], [509, 126, 10, 30]]
        right: [[347, 89, 31, 10], [311, 90, 30, 10], [376, 96, 10, 32], [377, 134, 9, 31]]
      - name: 3
        left: [[478, 261, 30, 9], [443, 259, 30, 10], [506, 234, 10, 30], [508, 198, 9, 31]]
        right: [[348, 273, 31, 10], [314, 272, 29, 10], [377, 246, 9, 31], [377, 209, 9, 31]]
      - name: 4
        left: [[250, 249, 26, 10], [279, 251, 28, 10], [243, 224, 10, 28], [242, 192, 10, 29]]
        right: [[136, 262, 24, 10], [162, 263, 25, 10], [129, 237, 11, 27], [127, 206, 10, 28]]
known_sizes:
  - {object: board, dimension: width, value_m: 8}
  - {object: board, dimension: height, value_m: 5}
  - {object: board, dimension: 1-3, value_m: 9.433981132056603}
