"""pm5dof_fk_training: training the forward-kinematics network of section 5.1 (torch), and the research around it.

Not needed to run the graph: the FK node and ``pm5dof_fk`` import no torch. See this package's README.md.
"""
