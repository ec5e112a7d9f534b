"""Contact geometry, constraint Jacobians, friction and impact laws."""
