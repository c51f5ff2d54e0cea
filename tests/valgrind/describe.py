"""Print `guid modelIdentifier step vr=value ...` for cycles.c from a modelDescription.xml.
The start values are those of tests/python/conftest.py LIVELY (Real ones only), by name."""
import sys
import xml.etree.ElementTree as ET

LIVELY_REAL = {
    "dahlquist": {"k": 3.0, "u": 1.0},
    "rotor": {"vx0": 0.05, "vy0": 0.02, "omega0": 6.283185307179586, "drive.torque": 0.03378703},
    "pins": {"pin[1].force": 2000.0},
    "controller": {"omega": 140.0, "theta": 0.3, "x": 4.8e-3, "noise": 1e-4},
}

root = ET.parse(sys.argv[1]).getroot()
name = sys.argv[2]
ident = root.find("CoSimulation").get("modelIdentifier")
de = root.find("DefaultExperiment")
step = de.get("stepSize") if de is not None and de.get("stepSize") else "0.001"
vrs = {sv.get("name"): sv.get("valueReference") for sv in root.iter("ScalarVariable")}
# inputs first, so that vr[0] is an input (cycles.c sets it to NaN after init, which must be refused)
values = LIVELY_REAL.get(name, {})
sets = [f"{vrs[n]}={v!r}" for n, v in values.items()]
print(root.get("guid"), ident, step, " ".join(sets))
