"""The factor-maps figure is drawn and written; texture images keep the texels."""
import numpy as np

from brdfactor.factor import FactoredBRDF
from brdfactor.plot.factors import hemisphere_texels, plot_factor_maps, save_texture_pngs, texture_image


def _fac():
    y, x = np.mgrid[0:16, 0:16] / 15
    p = (0.2 + 0.8 * x)[..., None].repeat(3, 2)
    q = (0.1 + 0.9 * y)[..., None].repeat(3, 2)
    return FactoredBRDF([p, q], [0.5, 0.4, 0.3])


def test_texture_image_is_enlarged_and_normalised():
    fac = _fac()
    img = texture_image(fac.textures[0] * 0.5, scale=4)
    assert img.shape == (64, 64, 3) and img.max() == 1.0
    np.testing.assert_allclose(img[::4, ::4], fac.textures[0] / fac.textures[0].max())


def test_plot_and_pngs(tmp_path):
    from PIL import Image

    fac = _fac()
    plot_factor_maps(fac, tmp_path / "maps.png")
    im = Image.open(tmp_path / "maps.png")
    assert im.size[0] > 300 and np.asarray(im).std() > 0
    paths = save_texture_pngs(fac, tmp_path, scale=2)
    assert [p.name for p in paths] == ["p.png", "q.png"]
    assert Image.open(paths[0]).size == (32, 32)


def test_q_is_normalised_over_the_hemisphere_disc_only():
    """Texels outside the hemisphere's outline (never looked up) must not set the scale:
    a huge value in a corner leaves the valid region as bright as without it."""
    fac = _fac()
    m = fac.maps[1]
    inside = hemisphere_texels(m, fac.textures[1].shape)
    assert inside[8, 8] and not inside[0, 0] and not inside[15, 15] and 0.4 < inside.mean() < 0.78
    q = fac.textures[1].copy()
    q[~inside] = 1e6  # wild extrapolated texels in the corners
    img = texture_image(q, 1, mask=inside)
    assert img[inside].max() == 1.0 and img[inside].mean() > 0.3  # not black
    np.testing.assert_allclose(img[inside], (q / q[inside].max())[inside])
    assert np.all(img[~inside] == 1.0)  # clipped to white
    assert texture_image(q, 1).max() == 1.0 and texture_image(q, 1)[inside].max() < 1e-5  # the old look
    fig = plot_factor_maps(FactoredBRDF([fac.textures[0], q], fac.alpha))
    shown = np.asarray(fig.axes[1].images[0].get_array())
    assert shown[inside].max() == 1.0 and shown[inside].mean() > 0.3
    import matplotlib.pyplot as plt
    plt.close(fig)
