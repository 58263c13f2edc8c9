# One labelled corner of the square marker in the image (pixels, OpenCV convention:
# pixel centres at integer coordinates, u right, v down).
uint8 label          # 1..4: top-left, top-right, bottom-right, bottom-left in the marker frame O
float64 u_px
float64 v_px
