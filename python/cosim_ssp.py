"""Helpers for running SSP archives that `cosim export-ssp` writes in other Python tools.

- `ssd_parameter_set(ssp)`: fmpy's `simulate_ssp` applies none of an SSD's parameter values
  unless they are passed again as its `parameter_set` argument; this builds that argument from
  the SSD itself (every component's bindings, as `component.variable`).
- `libcosim_final_values(ssp, stop, variables)`: libcosim on the SSP, quiet (its debug log
  off), returning the named variables' values at the stop time.

    import sys; sys.path.insert(0, "python")
    from cosim_ssp import ssd_parameter_set
    from fmpy.ssp.simulation import simulate_ssp
    r = simulate_ssp("flagship.ssp", stop_time=2.0, step_size=1e-3,
                     parameter_set=ssd_parameter_set("flagship.ssp"))
"""


def ssd_parameter_set(ssp):
    """The SSD's parameter values as the `component.variable` parameter set fmpy applies."""
    from fmpy.ssp.ssd import Parameter, ParameterSet, find_components, read_ssd
    ssd = read_ssd(str(ssp))
    ps = ParameterSet(name="bindings")
    for c in find_components(ssd.system):
        for b in c.parameterBindings:
            for s in b.parameterValues:
                for p in s.parameters:
                    ps.parameters.append(Parameter(name=f"{c.name}.{p.name}", type=p.type, value=p.value))
    return ps


def libcosim_final_values(ssp, stop, variables):
    """Run the SSP in libcosim to `stop` (s) and return {"component.variable": value} for the
    Real and Integer `variables`, read through libcosim's own value interface."""
    import zipfile

    from fmpy import read_model_description
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    log_output_level(CosimLogLevel.WARNING)
    ex = CosimExecution.from_ssp_file(str(ssp))
    last = CosimObserver.create_last_value()
    ex.add_observer(last)
    index = {s.name.decode(): s.index for s in ex.slave_infos()}
    with zipfile.ZipFile(ssp) as z:
        mds = {}
        for inst in {v.split(".", 1)[0] for v in variables}:
            with z.open(f"resources/{inst}.fmu") as f:
                mds[inst] = {v.name: v for v in read_model_description(f).modelVariables}
    assert ex.simulate_until(int(round(stop * 1e9)))
    out = {}
    for name in variables:
        inst, var = name.split(".", 1)
        v = mds[inst][var]
        get = last.last_real_values if v.type == "Real" else last.last_integer_values
        out[name] = get(index[inst], [v.valueReference])[0]
    return out
