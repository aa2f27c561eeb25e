#!/usr/bin/env bash
# Build the demo data (sample_gpkg/) and the test inputs (tests/data/) of urbandict
# from the real, published datasets staged under the shared data folder.
#
# Usage: scripts/make_sample_data.sh [SHARED_DATA_DIR]
#   SHARED_DATA_DIR defaults to $(dirname "$0")/../../shared/data
#
# Needs gdal-bin (ogr2ogr, gdal_translate, gdaladdo, ogrinfo, gdalinfo) and a python3 with
# GDAL's osgeo bindings (Debian's /usr/bin/python3; override with $PYTHON).
# Idempotent: every output listed below is removed and regenerated; sources are only read.
set -euo pipefail

here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/.." && pwd)"
src="${1:-$here/../../shared/data}"
src="$(cd "$src" && pwd)"
PYTHON="${PYTHON:-/usr/bin/python3}"

sample="$root/sample_gpkg"
tdata="$root/tests/data"

for d in momepy-bubenec catatom2osm-tenerife solaris-atlanta-spacenet \
         opengeos-alexandria-buildings-dsm nlextract-otterlo-bgt; do
    [[ -d "$src/$d" ]] || { echo "missing source folder $src/$d" >&2; exit 1; }
done
"$PYTHON" -c 'from osgeo import gdal, ogr' 2>/dev/null ||
    { echo "$PYTHON has no osgeo (GDAL) bindings" >&2; exit 1; }

# Fixed GeoPackage timestamps (gpkg_contents.last_change) so reruns give the same bytes;
# no .aux.xml side files next to sources or outputs.
export OGR_CURRENT_DATE="2000-01-01T00:00:00.000Z"
export GDAL_PAM_ENABLED=NO

BUB="$src/momepy-bubenec/bubenec.gpkg"
TEN="$src/catatom2osm-tenerife"
ATL="$src/solaris-atlanta-spacenet"
ALX="$src/opengeos-alexandria-buildings-dsm"
OTT="$src/nlextract-otterlo-bgt"

# ---------------------------------------------------------------- clean outputs
mkdir -p "$sample" "$tdata"
rm -f "$sample"/bubenec.gpkg "$sample"/tenerife.gpkg "$sample"/atlanta.gpkg \
      "$sample"/atlanta.tif "$sample"/alexandria.gpkg "$sample"/alexandria_hag.tif
rm -f "$tdata"/alexandria_buildings_ftus.{shp,shx,dbf,prj,cpg} \
      "$tdata"/alexandria_buildings_26918.gpkg \
      "$tdata"/bubenec_plots_4326.geojson \
      "$tdata"/tenerife_parcels.fgb "$tdata"/tenerife_parcels.sqlite \
      "$tdata"/otterlo_perceel.gml "$tdata"/otterlo_perceel.gfs \
      "$tdata"/otterlo_perceel_polygons.gfs
rm -rf "$tdata"/bad

# ---------------------------------------------------------------- sample_gpkg/
echo "== sample_gpkg/bubenec.gpkg"
# plots + buildings as published (FIDs, attributes, EPSG:3857); streets/tessellation/dtm left out.
ogr2ogr -f GPKG "$sample/bubenec.gpkg" "$BUB" plots buildings

echo "== sample_gpkg/tenerife.gpkg"
ogr2ogr -f GPKG "$sample/tenerife.gpkg" "$TEN/parcel.gpkg" parcel -nln parcels
# Dissolve the 722 cons.gpkg features per building: key = localId before "_part"
# (features without "_part" keep their whole localId). Union of geometries, max floors,
# count of merged features. Promoted to MultiPolygon so the layer has a single type.
ogr2ogr -f GPKG -update "$sample/tenerife.gpkg" "$TEN/cons.gpkg" -nln buildings \
    -nlt PROMOTE_TO_MULTI -dialect SQLite -sql "
    SELECT CASE WHEN instr(localId, '_part') > 0
                THEN substr(localId, 1, instr(localId, '_part') - 1)
                ELSE localId END               AS building_ref,
           CAST(max(numberOfFloorsAboveGround) AS INTEGER) AS floors,
           CAST(count(*) AS INTEGER)           AS parts,
           ST_Union(geom)                      AS geom
    FROM cons GROUP BY 1 ORDER BY 1"

echo "== sample_gpkg/atlanta.gpkg + atlanta.tif"
# Keep the label columns that carry values; the other OSM tag columns are empty strings in
# every feature, and z_order / way_area (-999999) / origlen (0) are constant placeholders.
ogr2ogr -f GPKG "$sample/atlanta.gpkg" "$ATL/geotiff_labels.geojson" -nln buildings \
    -select osm_id,building,name,tags,origarea,partialDec,truncated
gdal_translate -q -of GTiff -co TILED=YES -co COMPRESS=DEFLATE -co PREDICTOR=2 \
    "$ATL/sample_geotiff.tif" "$sample/atlanta.tif"
gdaladdo -q -r average --config COMPRESS_OVERVIEW DEFLATE --config PREDICTOR_OVERVIEW 2 \
    "$sample/atlanta.tif" 2 4 8

echo "== sample_gpkg/alexandria.gpkg + alexandria_hag.tif"
ogr2ogr -f GPKG "$sample/alexandria.gpkg" "$ALX/buildings.geojson" buildings -nln buildings
gdal_translate -q -of GTiff -co TILED=YES -co COMPRESS=DEFLATE -co PREDICTOR=3 \
    "$ALX/hag.tif" "$sample/alexandria_hag.tif"
gdaladdo -q -r average --config COMPRESS_OVERVIEW DEFLATE --config PREDICTOR_OVERVIEW 3 \
    "$sample/alexandria_hag.tif" 2 4

# ---------------------------------------------------------------- tests/data/
echo "== tests/data/alexandria_buildings_ftus.shp (EPSG:2283, US survey feet)"
ogr2ogr -f "ESRI Shapefile" -t_srs EPSG:2283 -lco ENCODING=UTF-8 \
    "$tdata/alexandria_buildings_ftus.shp" "$ALX/buildings.geojson" buildings \
    -nln alexandria_buildings_ftus
ogrinfo -so "$tdata/alexandria_buildings_ftus.shp" alexandria_buildings_ftus |
    grep -q 'US survey foot' || { echo "EPSG:2283 .prj does not read back as US survey foot" >&2; exit 1; }

echo "== tests/data/alexandria_buildings_26918.gpkg"
ogr2ogr -f GPKG -t_srs EPSG:26918 "$tdata/alexandria_buildings_26918.gpkg" \
    "$ALX/buildings.geojson" buildings -nln buildings

echo "== tests/data/bubenec_plots_4326.geojson"
# CAST(fid ...) + 0 so the original FID becomes an ordinary field instead of the FID.
ogr2ogr -f GeoJSON -t_srs EPSG:4326 -lco RFC7946=YES -lco COORDINATE_PRECISION=15 \
    -lco WRITE_BBOX=NO "$tdata/bubenec_plots_4326.geojson" "$BUB" -nln bubenec_plots_4326 \
    -sql "SELECT CAST(fid AS INTEGER) + 0 AS src_fid, ID, ID_2, TYPPPD_KOD, KATUZE_KOD,
                 OBEC_KOD, geom FROM plots ORDER BY fid"
"$PYTHON" - "$tdata/bubenec_plots_4326.geojson" <<'EOF'
import json, sys
d = json.load(open(sys.argv[1]))
dec = [len(repr(c).split('.')[1]) for f in d["features"]
       for ring in f["geometry"]["coordinates"] for p in ring for c in p]
assert len(d["features"]) == 407, len(d["features"])
assert sum(x >= 9 for x in dec) / len(dec) > 0.99, "coordinates lost precision"
print(f"   {len(dec)} ordinates, {sum(x >= 9 for x in dec)} with >= 9 decimals, min {min(dec)}")
EOF

echo "== tests/data/tenerife_parcels.fgb + .sqlite"
ogr2ogr -f FlatGeobuf "$tdata/tenerife_parcels.fgb" "$TEN/parcel.gpkg" parcel -nln tenerife_parcels
# INIT_WITH_EPSG=NO: spatial_ref_sys holds only the CRS used (else the file is 6.7 MB)
ogr2ogr -f SQLite -dsco SPATIALITE=YES -dsco INIT_WITH_EPSG=NO "$tdata/tenerife_parcels.sqlite" "$TEN/parcel.gpkg" parcel \
    -nln tenerife_parcels

echo "== tests/data/otterlo_perceel.gml + .gfs (copies)"
cp "$OTT/brk_kadastralekaart_perceel.gml" "$tdata/otterlo_perceel.gml"
cp "$OTT/brk_kadastralekaart_perceel.gfs" "$tdata/otterlo_perceel.gfs"
chmod u+w "$tdata/otterlo_perceel.gml" "$tdata/otterlo_perceel.gfs"
# The published .gfs exposes only the label point (plaatscoordinaten). An alternative
# template that also declares the parcel boundary (begrenzingPerceel); use it with
#   ogrinfo -oo GFS_TEMPLATE=tests/data/otterlo_perceel_polygons.gfs tests/data/otterlo_perceel.gml
"$PYTHON" - "$OTT/brk_kadastralekaart_perceel.gfs" "$tdata/otterlo_perceel_polygons.gfs" <<'EOF'
import re, sys
s = open(sys.argv[1], encoding="utf-8").read()
old = "    <!--POINT-->\n    <GeometryType>1</GeometryType>\n"
assert old in s, "unexpected .gfs layout"
s = s.replace(old, """    <GeomPropertyDefn>
      <Name>begrenzingPerceel</Name>
      <ElementPath>begrenzingPerceel</ElementPath>
      <Type>Polygon</Type>
    </GeomPropertyDefn>
    <GeomPropertyDefn>
      <Name>plaatscoordinaten</Name>
      <ElementPath>plaatscoordinaten</ElementPath>
      <Type>Point</Type>
    </GeomPropertyDefn>
""")
# the cached extent in the published .gfs is the label points' extent: drop it
s = re.sub(r"    <DatasetSpecificInfo>.*?</DatasetSpecificInfo>\n", "", s, flags=re.S)
open(sys.argv[2], "w", encoding="utf-8").write(s)
EOF

echo "== tests/data/bad/"
"$PYTHON" "$tdata/make_bad_inputs.py" "$src" "$tdata/bad"

# ---------------------------------------------------------------- summary
echo
echo "== summary"
"$PYTHON" - "$root" "$tdata/otterlo_perceel_polygons.gfs" <<'EOF'
import os, sys
from osgeo import gdal, ogr, osr
gdal.UseExceptions()
root, gfs = sys.argv[1], sys.argv[2]

def epsg(srs):
    if srs is None:
        return "none"
    a = srs.GetAuthorityCode(None)
    if a:
        return "EPSG:" + a
    s = srs.Clone()
    if s.AutoIdentifyEPSG() == 0 and s.GetAuthorityCode(None):
        return "EPSG:" + s.GetAuthorityCode(None) + " (identified)"
    return "unidentified: " + (srs.GetName() or "?")

rows = []
files = []
for sub in ("sample_gpkg", "tests/data", "tests/data/bad"):
    d = os.path.join(root, sub)
    for n in sorted(os.listdir(d)):
        p = os.path.join(d, n)
        if not os.path.isfile(p) or n.endswith((".md", ".py", ".shx", ".dbf", ".prj",
                                                  ".cpg", ".gfs")):
            continue
        files.append((os.path.join(sub, n), p))

for rel, p in files:
    size = os.path.getsize(p)
    if p.endswith(".tif"):
        ds = gdal.Open(p)
        b = ds.GetRasterBand(1)
        ovr = ",".join(str(round(ds.RasterXSize / b.GetOverview(i).XSize))
                       for i in range(b.GetOverviewCount()))
        rows.append((rel, size, "(raster)", f"{ds.RasterXSize}x{ds.RasterYSize} "
                     f"{gdal.GetDataTypeName(b.DataType)} ovr {ovr or '-'} "
                     f"block {b.GetBlockSize()[0]}x{b.GetBlockSize()[1]}", "",
                     epsg(ds.GetSpatialRef())))
        continue
    try:
        ds = gdal.OpenEx(p, gdal.OF_VECTOR)
        if ds is None:
            raise RuntimeError("not recognised")
        for i in range(ds.GetLayerCount()):
            lyr = ds.GetLayer(i)
            d = lyr.GetLayerDefn()
            gts = []
            for g in range(d.GetGeomFieldCount()):
                gts.append(ogr.GeometryTypeToName(d.GetGeomFieldDefn(g).GetType()))
            rows.append((rel, size, lyr.GetName(), "/".join(gts) or "None",
                         lyr.GetFeatureCount(), epsg(lyr.GetSpatialRef())))
            size = ""
        if rel.endswith("otterlo_perceel.gml"):
            ds2 = gdal.OpenEx(p, gdal.OF_VECTOR, open_options=["GFS_TEMPLATE=" + gfs])
            lyr = ds2.GetLayer(0)
            d = lyr.GetLayerDefn()
            gts = "/".join(ogr.GeometryTypeToName(d.GetGeomFieldDefn(g).GetType())
                           for g in range(d.GetGeomFieldCount()))
            rows.append(("  (with -oo GFS_TEMPLATE=otterlo_perceel_polygons.gfs)", "",
                         lyr.GetName(), gts, lyr.GetFeatureCount(),
                         epsg(lyr.GetSpatialRef())))
    except Exception as e:  # the deliberately broken inputs land here
        rows.append((rel, size, "(fails to open/read)", str(e).splitlines()[0][:60], "", ""))

w = [max(len(str(r[i])) for r in rows + [("file", "bytes", "layer", "geometry", "count", "CRS")])
     for i in range(6)]
hdr = ("file", "bytes", "layer", "geometry", "count", "CRS")
print(" | ".join(str(h).ljust(w[i]) for i, h in enumerate(hdr)))
print("-+-".join("-" * x for x in w))
for r in rows:
    print(" | ".join(str(c).ljust(w[i]) for i, c in enumerate(r)))

def du(sub, recursive):
    t = 0
    for dp, dn, fn in os.walk(os.path.join(root, sub)):
        t += sum(os.path.getsize(os.path.join(dp, f)) for f in fn)
        if not recursive:
            break
    return t
print()
print(f"sample_gpkg total: {du('sample_gpkg', False)/1e6:.2f} MB; "
      f"tests/data total: {du('tests/data', True)/1e6:.2f} MB")
EOF
