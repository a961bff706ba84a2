vehicle: car-1
keypoints: 500
