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
        left: [[226, 222, 19, 22], [152, 213, 27, 17]]
        right: [[303, 199, 30, 21], [232, 190, 20, 16]]
      - name: 2
        left: [[226, 222, 19, 22], [201, 280, 28, 17], [264, 289, 13, 22]]
        right: [[303, 199, 30, 21], [336, 251, 19, 17], [356, 260, 12, 22]]
      - name: 3
        left: [[134, 264, 19, 23], [201, 280, 28, 17], [171, 333, 13, 22]]
        right: [[252, 237, 30, 21], [336, 251, 19, 17], [306, 301, 13, 21]]
      - name: 6
        left: [[219, 345, 28, 18], [264, 289, 13, 22]]
        right: [[320, 313, 19, 18], [356, 260, 12, 22]]
  - name: ball
    type: sphere
    view: turned
    detector: sobel
    threshold: 15
    ellipses:
      - name: outline
        left: [335, 49, 111, 116]
        right: [280, 49, 101, 107]
  - name: can
    type: cylinder
    view: turned
    detector: sobel
    threshold: 15
    ellipses:
      - name: base
        left: [143, 169, 65, 30]
        right: [95, 154, 64, 26]
      - name: top
        left: [119, 83, 73, 48]
        right: [105, 65, 72, 46]
known_sizes:
  - {object: box, dimension: length, value_m: 0.024}
  - {object: box, dimension: width, value_m: 0.017999999999999999}
  - {object: box, dimension: height, value_m: 0.014}
  - {object: ball, dimension: radius, value_m: 0.0094249999999999994}
  - {object: can, dimension: radius, value_m: 0.0064999999999999997}
  - {object: can, dimension: height, value_m: 0.016}
