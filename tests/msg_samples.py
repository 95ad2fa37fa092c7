"""One sample value of each dps_msgs type, as plain field dictionaries (shared by tests)."""
SAMPLES = {
    "VesselState": dict(step=12345678901, eta=[1.5, -2.25, 0.349], nu=[0.1, -0.02, 0.001],
                        tau=[2.0e6, -1.5e5, 3.0e6]),
    "ControlForce": dict(step=42, tau=[2.268e6, -2.272e6, 1.0], tau_cmd=[3.0e6, -9.0e6, 1.0],
                         saturated=[True, True, False]),
    "Reference": dict(step=7, eta_d=[10.0, -10.0, 0.349], eta_d_dot=[0.5, -0.5, 0.007],
                      eta_target=[10.0, -10.0, 0.349], waypoint_index=3, finished=True),
    "ControllerStatus": dict(step=9, controller="rafc", s=[0.1, -0.2, 0.003],
                             delta_rc=[1.0e4, -2.0e4, 3.0e5], theta_min=[-2.0e6, -2.0e6, -3.0e6],
                             theta_max=[2.0e6, 2.0e6, 3.0e6], theta_norm=[1.0e7, 1.1e7, 1.5e7],
                             projection_active=[False, True, False]),
    "EnvironmentForce": dict(step=11, wave=[1.5e5, -1.3e5, 4.8e6], wind=[300.0, 20.0, -5.0],
                             current_velocity=[1.73, 1.0, 0.0],
                             current=[8.7e4, 2.7e5, -4.4e6]),
    "ThrusterCommand": dict(step=13, rpm=[250.0, -125.5, 0.0], angle=[1.5707963267948966, 0.0,
                                                                      -0.25],
                            thrust=[2.0e5, -5.04e4, 0.0]),
    "ThrusterState": dict(step=14, name=["bow tunnel 1", "port main", "azimuth"],
                          thrust=[1.9e5, 7.99e5, 0.0], rpm=[243.7, 160.0, 0.0],
                          angle=[1.5707963267948966, 0.0, 3.0],
                          available=[True, False, True]),
    "ThrustAllocation": dict(step=15, tau_demand=[1.0e6, -9.0e5, 2.0e7],
                             tau_allocated=[1.0e6, -8.0e5, 2.0e7],
                             tau_unattained=[0.0, -1.0e5, 0.0],
                             available=[True, True, False], status="solved"),
}
SAMPLES["SensorMeasurement"] = dict(step=13, gnss_valid=True, gnss_dropout=False,
                                    position=[10.25, -4.5], gnss_std=0.0403,
                                    gyro_valid=False, gyro_dropout=True, heading=0.5,
                                    gyro_std=0.0047, tau=[1.0e5, -2.0e4, 3.0e6])
SAMPLES["SelectorStatus"] = dict(step=18000, event="changeover", reason="heartbeat",
                                 online="b", standby="", subject="a", held_steps=3,
                                 changeovers=1, detail="no heartbeat of a for 0.312 s")
SAMPLES["ControllerHeartbeat"] = dict(name="a", incarnation=2**63 + 12345, sequence=77,
                                      last_step=-1, healthy=True, synced=False,
                                      detail="rejoining")
STAMP = (1234, 500000000)
FRAME = "odom_ned"


def fill_rclpy(cls, fields):
    msg = cls()
    msg.header.stamp.sec, msg.header.stamp.nanosec = STAMP
    msg.header.frame_id = FRAME
    for key, value in fields.items():
        setattr(msg, key, value)
    return msg
