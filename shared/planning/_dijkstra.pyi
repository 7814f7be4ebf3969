import numpy as np
import numpy.typing as npt

def search(
    indptr: npt.NDArray[np.int64],
    dst: npt.NDArray[np.int32],
    rev_indptr: npt.NDArray[np.int64],
    rev_edge: npt.NDArray[np.int64],
    src: npt.NDArray[np.int32],
    cost: npt.NDArray[np.float64],
    sources: npt.NDArray[np.int64],
    targets: npt.NDArray[np.int64],
    pred_fwd: npt.NDArray[np.int64],
    pred_bwd: npt.NDArray[np.int64],
    limit: float,
    /,
) -> int: ...
