"""Path following and goal navigation (Nav2 controller and bt_navigator semantics)."""
