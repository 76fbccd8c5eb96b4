"""pm5dof_graph: the plumbing of the pm5dof node graph, and nothing of the model.

``nodes`` (the one table of the graph), ``topics`` (the topic table, QoS), ``messages`` (every topic's message),
``codec`` (CDR without message objects), ``node`` (the base node and its parameters), ``handshake`` (the start
gate), ``spin`` (the spin loop), ``lines`` (what a node prints for its supervisor), ``scheduling``, ``params``
(the parameters and the one loader), ``domains`` (ROS domain reservation), ``probe``. Importing the package
imports none of them; only ``node``, ``handshake`` and ``spin`` import rclpy, and nothing here imports casadi or
torch (tested).
"""
