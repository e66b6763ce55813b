"""ocra_coms: the zenoh wire protocol, the controller server and the client side (to come)."""
