"""Demeter FMUs under fmpy (PyPI): validation, simulation against `demeter run`, a Python
master driving a coupled body, and the FMU layer's overhead. Run by fmu/tests/fmpy.rs with
the paths it packs; prints its figures and exits non-zero on the first failed check."""
import csv, sys, time
import numpy as np
import fmpy
from fmpy.validation import validate_fmu
from fmpy.fmi2 import FMU2Slave
from fmpy import read_model_description, extract

fmus = dict(a.split('=', 1) for a in sys.argv[1:] if '=' in a)


def check(cond, msg):
    if not cond:
        print('FAILED:', msg)
        sys.exit(1)


# 1. validation, FMI 2 and 3
for key in ['conveyor2', 'conveyor3', 'pear2', 'pear3', 'press2', 'press3']:
    problems = validate_fmu(fmus[key])
    print(f'validate {key}: {len(problems)} problem(s)')
    check(not problems, f'{key}: {problems}')

# 2. the conveyor for 2 s with a belt-speed signal against `demeter run` of the same scene
ref = list(csv.DictReader(open(fmus['reference_csv'])))
ref_t = np.array([float(r['time_s']) for r in ref])
cols = {'transfer.mass': 'transfer_crossed_mass_kg', 'feed_belt.force.x': 'feed_belt_Fx_N',
        'particles.count': 'particles_in_model', 'chute.force.z': 'chute_Fz_N'}
signal = np.array([(0.0, 1.0), (1.0, 1.0), (1.0, 1.3), (2.0, 1.3)],
                  dtype=[('time', np.float64), ('feed_belt.belt_speed', np.float64)])
for key in ['conveyor2', 'conveyor3']:
    t0 = time.perf_counter()
    r = fmpy.simulate_fmu(fmus[key], stop_time=2.0, output_interval=0.01, input=signal,
                          output=list(cols))
    wall = time.perf_counter() - t0
    worst, compared, after = 0.0, 0, 0.0
    for row in r:
        t = row['time']
        k = int(np.argmin(np.abs(ref_t - t)))
        if abs(ref_t[k] - t) > 1e-9:
            continue
        for name, col in cols.items():
            a, b = float(row[name]), float(ref[k][col])
            d = abs(a - b) / max(abs(b), 1e-300) if b != 0 else abs(a)
            if t < 1.0 - 1e-9:
                worst = max(worst, d)
                compared += 1
            elif name == 'feed_belt.force.x':
                after = max(after, abs(a - b))
    print(f'{key}: 2 s simulated in {wall:.2f} s under fmpy (real-time factor {2.0 / wall:.4f}); '
          f'{compared} values before the speed change, worst relative difference to demeter run '
          f'{worst:.2e}; after it the belt force departs by up to {after:.3e} N')
    check(compared > 300, 'too few compared values')
    check(worst <= 1e-12, f'{key}: outputs differ from demeter run by {worst:e}')
    check(after > 1e-6, f'{key}: the belt-speed input had no effect')
print(f'demeter run of the same scene: {fmus["reference_wall"]} s wall for 2 s')

# 3. a Python master drives the plate into the bed at constant speed
for key in ['press2', 'press3']:
    md = read_model_description(fmus[key])
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzipdir = extract(fmus[key])
    if key == 'press2':
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                        modelIdentifier=md.coSimulation.modelIdentifier, instanceName='press')
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        set_real, get_real = fmu.setReal, fmu.getReal
        do_step = lambda t, h: fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
    else:
        from fmpy.fmi3 import FMU3Slave
        fmu = FMU3Slave(guid=md.guid, unzipDirectory=unzipdir,
                        modelIdentifier=md.coSimulation.modelIdentifier, instanceName='press')
        fmu.instantiate()
        fmu.enterInitializationMode(startTime=0.0)
        fmu.exitInitializationMode()
        set_real, get_real = fmu.setFloat64, fmu.getFloat64
        do_step = lambda t, h: fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
    h, t = 2e-4, 0.0
    bed_weight = 108 * 4.0 / 3.0 * np.pi * 0.004 ** 3 * 2500.0 * 9.81
    z0, v = 0.032, -0.01
    plate, floor, zs = [], [], []
    for k in range(3000):                       # 0.6 s: settle 0.2 s, then press
        moving = t >= 0.2
        z = z0 + (v * (t - 0.2) if moving else 0.0)
        set_real([vr['plate.pose.z'], vr['plate.velocity.vz']], [z, v if moving else 0.0])
        do_step(t, h)
        t += h
        fz, bz = get_real([vr['plate.force.z'], vr['box.force.z']])
        plate.append(fz)
        floor.append(bz)
        zs.append(z)
    fmu.terminate()
    fmu.freeInstance()
    plate, floor = np.array(plate), np.array(floor)
    # late in the press (last 0.05 s): the floor carries the bed's weight plus the plate's push
    late = slice(-250, None)
    balance = np.mean(-floor[late]) - bed_weight - np.mean(plate[late])
    print(f'{key}: plate pushed {np.mean(plate[late]):.3f} N into the bed at {-v} m/s after '
          f'{-v * 0.4 * 1e3:.1f} mm; floor carries {np.mean(-floor[late]):.3f} N = bed '
          f'{bed_weight:.3f} N + plate; imbalance {balance:.3f} N')
    check(np.all(np.abs(plate[:900]) < 1e-9), 'force on the plate before it reaches the bed')
    check(np.mean(plate[late]) > bed_weight, 'the pressed bed must resist more than its weight')
    check(abs(balance) < 0.05 * np.mean(-floor[late]), 'floor = bed weight + plate force')

# 4. overhead of the FMU layer per doStep: a tiny scene, one DEM step per doStep, against the
#    same number of DEM steps in one doStep
md = read_model_description(fmus['press2'])
unzipdir = extract(fmus['press2'])
def run(n_calls, h):
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName='o')
    fmu.instantiate(); fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode(); fmu.exitInitializationMode()
    vrs = [v.valueReference for v in md.modelVariables if v.causality == 'output']
    t, t0 = 0.0, time.perf_counter()
    for _ in range(n_calls):
        fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        fmu.getReal(vrs)
        t += h
    wall = time.perf_counter() - t0
    fmu.terminate(); fmu.freeInstance()
    return wall
window = 2e-4
many = run(2000, window)
one = run(1, 2000 * window)
print(f'overhead: {(many - one) / 2000 * 1e6:.1f} µs per doStep + getReal (2000 windows one per '
      f'call: {many:.3f} s; in one call: {one:.3f} s)')
print('all fmpy checks passed')
