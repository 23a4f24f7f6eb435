# expect: model: reduced needs the rear pair like the front
model: reduced
robot: {rear: {h_com: 0.02}}
sweep: {frequency: [8, 9]}
