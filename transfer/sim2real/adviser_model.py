"""The MLflow pyfunc model of an adviser, defined from code (MLflow "models from code"), so that loading it runs
this file instead of unpickling an object.  ``predict`` takes a table of signals (pandas DataFrame, one row per
step, columns named after the signals) and returns the adviser's predictions, one column per GVF."""
from pathlib import Path

import mlflow
import pandas as pd
from mlflow.pyfunc import PythonModel

from gvf.advisers import Adviser, find_adviser_folder


class AdviserModel(PythonModel):
    def load_context(self, context):
        self.adviser = Adviser.load(find_adviser_folder(Path(context.artifacts["adviser"])))

    def predict(self, context, model_input: pd.DataFrame, params=None) -> pd.DataFrame:
        table = {c: model_input[c].to_numpy(dtype=float) for c in model_input.columns}
        return pd.DataFrame(self.adviser.predict_table(table), columns=self.adviser.names)


mlflow.models.set_model(AdviserModel())
