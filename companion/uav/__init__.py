"""UAV (helicopter) control: hover FIS, eq 17 pulses, CCPM mixing, throttle ramps, flight phases
(paper section 3). Pure: no I/O, no clock; see :class:`companion.uav.core.UavCore`."""
