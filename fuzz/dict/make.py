# Writes fuzz/dict/*.dict (run from the repository root): libFuzzer
# dictionaries of the tokens each reader looks for, escaped as libFuzzer
# reads them. The style tokens come from the shipped styles.
import re
D='fuzz/dict'
def esc(t):
    b=t.encode('latin-1') if all(ord(c)<256 for c in t) else t.encode()
    o=''
    for c in b:
        if c in (0x22,0x5c): o+='\\'+chr(c)
        elif 0x20<=c<0x7f: o+=chr(c)
        else: o+='\\x%02X'%c
    return '"'+o+'"'
def write(name, toks):
    with open(f'{D}/{name}.dict','w') as f:
        for t in sorted(set(toks)):
            if t: f.write(esc(t)+'\n')
xml=['<?xml version="1.0" encoding="UTF-8"?>','<osm version="0.6">','</osm>','<node','<way','<relation','<nd','<tag','<member','<bounds','<remark>','</remark>','<meta','<note>','</node>','</way>','</relation>','/>','>',' id="',' lat="',' lon="',' ref="',' k="',' v="',' type="',' role="','node','way','relation','outer','inner',' minlat="',' minlon="',' maxlat="',' maxlon="','&amp;','&lt;','&#x41;','&#65;','<![CDATA[',']]>','<!--','-->','<!DOCTYPE','runtime error:','"-1"','"1e400"','"NaN"','highway','building','area','multipolygon']
write('osm_xml', xml)
js=['{','}','[',']',':',',','"elements"','"type"','"node"','"way"','"relation"','"id"','"lat"','"lon"','"nodes"','"members"','"ref"','"role"','"tags"','"geometry"','"bounds"','"minlat"','"minlon"','"maxlat"','"maxlon"','"remark"','"runtime error: "','"version"','"generator"','"osm3s"','"outer"','"inner"','"center"','null','true','false','-1','1e400','0.0','"\\u0000"']
write('osm_json', js)
graph=['{','}','[',']',':',',','"data"','"id"','"error"','"message"','"type"','"code"','"error_subcode"','"is_transient"','"fbtrace_id"','null','true','false','1e400']
g=open('crates/mapillary/src/graph.rs').read()
graph+= ['"'+m+'"' for m in re.findall(r'"([a-z_0-9]+)"', g)]
write('graph', graph)
st=[]
for f in ['mapit','mia-2024']:
    t=open(f'crates/bev/styles/{f}.toml').read()
    st+=re.findall(r'^\s*\[\[?([A-Za-z0-9_.]+)\]\]?', t, re.M)
    st+=[k+' = ' for k in re.findall(r'^\s*([A-Za-z0-9_]+)\s*=', t, re.M)]
    st+=['"'+v+'"' for v in re.findall(r'"([^"\n]{1,24})"', t)]
st+=['[',']','[[',']]','{','}','=','true','false','inf','nan','-0.0','1e308','"""',"'''",'\n']
write('style', st)
http=['GET ','POST ','OPTIONS ',' HTTP/1.1\r\n','\r\n','\r\n\r\n','Content-Length: ','content-length:','Connection: close','Host: ','Authorization: ','?','&','=','%','%2','+','/graph/','/tiles/','/overpass/','/nominatim/search','/cdn/','/_control/fault','18446744073709551616']
write('http', http)
npy=["\x93NUMPY","\x01\x00","\x02\x00","{'descr': ","'|b1'","'|u1'","'<f4'","'<f8'","'fortran_order': ","False","True","'shape': ","(",")",",",", }","\n"]
write('npy', npy)
pk=["ctorch._utils\n_rebuild_tensor_v2\n","ctorch._utils\n_rebuild_parameter\n","ccollections\nOrderedDict\n","ctorch\nFloatStorage\n","ctorch\nHalfStorage\n","ctorch\nBFloat16Storage\n","ctorch\nLongStorage\n","ctorch\nBoolStorage\n","storage","state_dict","cpu","\x80\x02","\x80\x04","\x95","}q\x00","(","t","R","b","Q","X","\x8c","\x94","q","h","e",".","K","J","M","\x8a","G"]
write('pickle', pk)
write('ckpt', pk+["PK\x03\x04","PK\x01\x02","PK\x05\x06","PK\x06\x06","PK\x06\x07","data.pkl","archive/data.pkl","archive/data/0","data/0","\x01\x00\x18\x00","\xff\xff\xff\xff"])
write('safetensors', ['{','}','[',']',':',',','"dtype"','"shape"','"data_offsets"','"F32"','"F16"','"BF16"','"F64"','"I64"','"U8"','"__metadata__"','18446744073709551615','\x00\x00\x00\x00\x00\x00\x00'])
