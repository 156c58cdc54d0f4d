"""The table probe: a table the driver does not sample as uploaded is refused."""

import numpy as np
import pytest

from tetsprite import TetspriteError
from tetsprite.renderer.table_probe import TableProbe, TableTooLargeError, check_table_size


def test_a_table_beyond_the_3d_texture_limit_is_refused():
    with pytest.raises(TableTooLargeError, match="table_res") as exc:
        check_table_size((4096, 4096, 64), 2**34, {"max_3d_texture_size": 2048, "renderer": "x"})
    assert isinstance(exc.value, TetspriteError)
    check_table_size((512, 512, 64), 2**28, {"max_3d_texture_size": 2048})


@pytest.mark.gl
def test_probe_compares_sampled_texels_with_the_upload(gl_context):
    import moderngl
    ctx = gl_context
    rng = np.random.default_rng(1)
    data = rng.random((8, 16, 16, 4), dtype=np.float32)        # (res_l, res_s, res_s, 4)
    with ctx:
        tex = ctx.texture3d((16, 16, 8), 4, data, dtype="f4")
        tex.filter = (moderngl.LINEAR, moderngl.LINEAR)
        probe = TableProbe(ctx, moderngl, {"renderer": "test"})
        try:
            probe.verify(tex, data)
            other = data.copy()
            other[0, 0, 0] += 0.5                                # a corner texel differs
            with pytest.raises(TableTooLargeError, match="sample back wrong"):
                probe.verify(tex, other)
        finally:
            tex.release()
            probe.release()
