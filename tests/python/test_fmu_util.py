"""Shared helpers of the FMU tests (no tests here): open a Stenosis2D FMU (FMI 2 or 3) as an FMPy slave with a
logger that records the messages, and read or write variables by name."""
import os
import tempfile
import zipfile

from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
from fmpy.fmi3 import FMU3Slave

FMU_DIR = os.environ.get("HEMOCOSIM_FMU_DIR", "target/fmu")
PATHS = {2: os.path.join(FMU_DIR, "Stenosis2D-fmi2.fmu"), 3: os.path.join(FMU_DIR, "Stenosis2D-fmi3.fmu")}
OUTPUTS = ["P_in", "dP", "P_distal", "WSS_max", "FFR_running"]


class Slave:
    """One FMU instance; `messages` collects (status, message) from the logger callback."""

    def __init__(self, version, tmp, name="s", guid=None):
        self.version = version
        path = PATHS[version]
        md = read_model_description(path)
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.kind = {v.name: v.type for v in md.modelVariables}
        unzip = tempfile.mkdtemp(dir=tmp)
        zipfile.ZipFile(path).extractall(unzip)
        self.messages = []
        token = guid if guid is not None else md.guid
        if version == 2:
            self.fmu = FMU2Slave(guid=token, unzipDirectory=unzip,
                                 modelIdentifier=md.coSimulation.modelIdentifier,
                                 instanceName=name)
            self.callbacks = fmi2CallbackFunctions()
            self.callbacks.logger = fmi2CallbackLoggerTYPE(
                lambda env, inst, status, cat, msg: self.messages.append((status, msg.decode())))
            self.fmu.instantiate(callbacks=self.callbacks)
        else:
            self.fmu = FMU3Slave(guid=token, unzipDirectory=unzip,
                                 modelIdentifier=md.coSimulation.modelIdentifier,
                                 instanceName=name)
            self.fmu.instantiate(
                logMessage=lambda env, status, cat, msg: self.messages.append(
                    (status, msg.decode())))

    def set(self, **values):
        for name, v in values.items():
            vr = [self.vr[name]]
            kind = self.kind[name]
            if kind in ("Real", "Float64"):
                (self.fmu.setReal if self.version == 2 else self.fmu.setFloat64)(vr, [float(v)])
            elif kind in ("Integer", "Int32"):
                (self.fmu.setInteger if self.version == 2 else self.fmu.setInt32)(vr, [int(v)])
            else:
                self.fmu.setBoolean(vr, [bool(v)])

    def get(self, *names):
        vrs = [self.vr[n] for n in names]
        return (self.fmu.getReal if self.version == 2 else self.fmu.getFloat64)(vrs)

    def init(self, **values):
        if self.version == 2:
            self.fmu.setupExperiment(startTime=0.0)
        self.set(**values)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def step(self, t, h):
        self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)

    def get_state(self):
        return self.fmu.getFMUstate() if self.version == 2 else self.fmu.getFMUState()

    def set_state(self, s):
        (self.fmu.setFMUstate if self.version == 2 else self.fmu.setFMUState)(s)

    def free_state(self, s):
        (self.fmu.freeFMUstate if self.version == 2 else self.fmu.freeFMUState)(s)

    def serialize(self, s):
        return (self.fmu.serializeFMUstate if self.version == 2 else self.fmu.serializeFMUState)(s)

    def deserialize(self, b):
        if self.version == 2:
            return self.fmu.deSerializeFMUstate(b)
        return self.fmu.deserializeFMUState(b)

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()
