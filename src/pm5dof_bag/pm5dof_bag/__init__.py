"""pm5dof_bag: recording runs as rosbag2/MCAP bags, reading them back, and their analysis."""
