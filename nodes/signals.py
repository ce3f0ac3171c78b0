"""What the inventory tells the apps above it, without importing them.

``node_retired(node, user)``: sent inside the transaction that takes a node out of
service; ``configs`` fails the node's unfinished configurations on it.
"""

from django.dispatch import Signal

node_retired = Signal()
