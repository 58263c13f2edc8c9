# vgrasp operator script (see io/include/vgrasp/io/operator_script_yaml.hpp)
format: vgrasp.operator_script/1
scene: paper_rig_example
calibration: stereo_calibration.yaml
registration: cayley
views:
  - {name: front, left: front_left.png, right: front_right.png}
  - {name: turned, left: turned_left.png, right: turned_right.png}
objects:
  - name: box
    type: cuboid
    view: front
    detector: sobel
    threshold: 15
    vertices:
      - name: 1
        left: [[149, 180, 30, 22], [178, 135, 20, 15], [217, 179, 12, 22]]
        right: [[205, 159, 18, 21], [182, 116, 25, 16], [223, 161, 12, 21]]
      - name: 2
        left: [[149, 180, 30, 22], [77, 199, 19, 16], [115, 246, 13, 21]]
        right: [[205, 159, 18, 21], [135, 174, 26, 16], [179, 221, 11, 21]]
      - name: 3
        left: [[97, 147, 30, 21], [77, 199, 19, 16], [64, 210, 13, 21]]
        right: [[121, 125, 18, 20], [135, 174, 26, 16], [94, 186, 11, 21]]
      - name: 6
        left: [[167, 243, 29, 22], [96, 261, 19, 16], [115, 246, 13, 21]]
        right: [[192, 221, 18, 21], [123, 237, 26, 16], [179, 221, 11, 21]]
  - name: ball
    type: sphere
    view: front
    detector: sobel
    threshold: 15
    ellipses:
      - name: outline
        left: [342, 171, 121, 126]
        right: [385, 157, 107, 113]
  - name: can
    type: cylinder
    view: front
    detector: sobel
    threshold: 15
    ellipses:
      - name: base
        left: [338, 134, 67, 27]
        right: [256, 125, 60, 26]
      - name: top
        left: [318, 43, 75, 48]
        right: [269, 42, 68, 44]
  - name: box
    type: cuboid
    view: turned
    detector: sobel
    threshold: 15
    vertices:
      - name: 1
        left: [[177, 211, 16, 25], [142, 180, 27, 10], [203, 203, 12, 22]]
        right: [[254, 188, 17, 24], [186, 159, 27, 9]]
      - name: 2
        left: [[177, 211, 16, 25], [107, 264, 28, 10], [171, 289, 13, 21]]
        right: [[254, 188, 17, 24], [226, 236, 27, 10], [270, 261, 12, 21]]
      - name: 3
        left: [[84, 216, 17, 25], [107, 264, 28, 10], [77, 293, 13, 21]]
        right: [[166, 190, 17, 25], [226, 236, 27, 10], [181, 265, 12, 22]]
      - name: 6
        left: [[195, 274, 15, 27], [126, 328, 28, 10], [171, 289, 13, 21]]
        right: [[211, 300, 27, 10], [270, 261, 12, 21]]
  - name: ball
    type: sphere
    view: turned
    detector: sobel
    threshold: 15
    ellipses:
      - name: outline
        left: [375, 97, 115, 120]
        right: [355, 94, 103, 109]
  - name: can
    type: cylinder
    view: turned
    detector: sobel
    threshold: 15
    ellipses:
      - name: base
        left: [235, 133, 65, 28]
        right: [157, 121, 63, 26]
      - name: top
        left: [213, 45, 74, 47]
        right: [168, 36, 70, 44]
known_sizes:
  - {object: box, dimension: length, value_m: 0.024}
  - {object: box, dimension: width, value_m: 0.017999999999999999}
  - {object: box, dimension: height, value_m: 0.014}
  - {object: ball, dimension: radius, value_m: 0.0094249999999999994}
  - {object: can, dimension: radius, value_m: 0.0064999999999999997}
  - {object: can, dimension: height, value_m: 0.016}
