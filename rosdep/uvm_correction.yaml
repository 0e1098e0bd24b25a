# rosdep keys that uvm_correction's package.xml uses and rosdep's public sources do not define.
# Add this file as a source once per machine (docs/dependencies.md):
#   echo "yaml file://$PWD/rosdep/uvm_correction.yaml" | sudo tee /etc/ros/rosdep/sources.list.d/50-uvm-correction.list
#   rosdep update
python3-distributed:
  debian: [python3-distributed]
  ubuntu: [python3-distributed]
  osx:
    pip:
      packages: [distributed]
python3-mcap-pip:
  debian:
    pip:
      packages: [mcap]
  osx:
    pip:
      packages: [mcap]
  ubuntu:
    pip:
      packages: [mcap]
python3-mujoco-core-pip:
  debian:
    pip:
      packages: [mujoco-core]
  osx:
    pip:
      packages: [mujoco-core]
  ubuntu:
    pip:
      packages: [mujoco-core]
python3-threadpoolctl:
  debian: [python3-threadpoolctl]
  ubuntu: [python3-threadpoolctl]
  osx:
    pip:
      packages: [threadpoolctl]
