"""pm5dof_graph: the plumbing of the pm5dof node graph, and nothing of the model.

``topics`` (the one topic table, QoS), ``codec`` (CDR without message objects), ``node`` (the base node and its
parameters), ``handshake`` (the start gate), ``spin`` (the spin loop), ``params`` (the params-file loader the
nodes' supervisor and the libraries share), ``domains`` (ROS domain reservation), ``supervisor`` (starting and
watching a run's processes). Importing the package imports none of them; ``topics``, ``codec`` and ``params``
import no ROS client library, and nothing here imports casadi or torch (tested).
"""
