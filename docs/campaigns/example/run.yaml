command: scripts/campaign.sh campaigns/example.yaml --workers 2 --out docs/campaigns/example
date: '2026-12-22T13:42:32Z'
machine: AMD EPYC, 2 logical cores, Linux 6.18.44-fc-v5701, Python 3.11.7, numpy 2.4.6, scipy 1.17.1
git:
  commit: cda6731f4058ea33215b88d4ebe8107b075e7f73
  dirty: false
versions:
  python: 3.11.7
  ros-jazzy-rclpy: 7.1.6
  ros-jazzy-rmw-fastrtps-cpp: 8.4.3
  numpy: 2.4.6
  scipy: 1.17.1
  rosbags: 0.11.9
  mcap: 1.6.0
  numba: 0.68.1
  matplotlib: 3.11.2
  PyYAML: 6.0.4
  dask: 2026.8.0
  distributed: 2026.8.0
  pyarrow: 26.0.1
  quadprog: 0.1.14
