# rosdep keys for the Python libraries para_sim_ros imports that ros/rosdistro's rosdep/python.yaml
# has no key for (checked against its snapshot of 2026-08-22), installed by pip at the versions
# requirements.txt pins. Add this file as a rosdep source, then `rosdep install`:
#   echo "yaml file://$PWD/rosdep.yaml" | sudo tee /etc/ros/rosdep/sources.list.d/50-para-sim-ros.list
#   rosdep update && rosdep install --from-paths . --ignore-src -y
python3-mcap-pip:
  debian: {pip: {packages: [mcap==1.6.0]}}
  ubuntu: {pip: {packages: [mcap==1.6.0]}}
python3-distributed-pip:
  debian: {pip: {packages: ["dask[distributed]==2026.11.0", distributed==2026.11.0]}}
  ubuntu: {pip: {packages: ["dask[distributed]==2026.11.0", distributed==2026.11.0]}}
python3-pyarrow-pip:
  debian: {pip: {packages: [pyarrow==26.0.1]}}
  ubuntu: {pip: {packages: [pyarrow==26.0.1]}}
python3-foxglove-sdk-pip:
  debian: {pip: {packages: [foxglove-sdk==0.30.3]}}
  ubuntu: {pip: {packages: [foxglove-sdk==0.30.3]}}
python3-lz4-pip:
  debian: {pip: {packages: [lz4==4.4.5]}}
  ubuntu: {pip: {packages: [lz4==4.4.5]}}
python3-zstandard-pip:
  debian: {pip: {packages: [zstandard==0.26.0]}}
  ubuntu: {pip: {packages: [zstandard==0.26.0]}}
